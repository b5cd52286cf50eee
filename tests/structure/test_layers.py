"""The package layering (scripts/check_layers.py) holds, and the checker catches each kind of violation."""
from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("check_layers", ROOT / "scripts" / "check_layers.py")
check_layers = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_layers)


def test_the_tree_keeps_its_layers():
    assert check_layers.check(ROOT) == []


@pytest.fixture()
def tree(tmp_path):
    """A copy of src/ to break on purpose."""
    shutil.copytree(ROOT / "src", tmp_path / "src", ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    return tmp_path


@pytest.mark.parametrize("path, line, expect", [
    ("tsquad_dynamics/tsquad_dynamics/model.py", "from tsquad_controller.pdc import PDCController",
     "tsquad_dynamics must not import tsquad_controller"),
    ("tsquad_controller/tsquad_controller/pdc.py", "import tsquad_formation.offsets",
     "tsquad_controller must not import tsquad_formation"),
    ("tsquad_msgs_py/tsquad_msgs_py/convert.py", "from tsquad_dynamics.model import POS",
     "tsquad_msgs_py must not import tsquad_dynamics"),
    ("tsquad_formation/tsquad_formation/offsets.py", "from tsquad_msgs_py import runtime as rt",
     "below the node shells but imports the ROS runtime"),
    ("tsquad_controller/tsquad_controller/logic.py", "from tsquad_msgs_py.msg import Odometry",
     "below the node shells but imports the ROS runtime"),
    ("tsquad_formation/tsquad_formation/formation_node.py", "from tsquad_msgs_py.msg import Odometry",
     "node module imports message classes at import time"),
    ("tsquad_formation/tsquad_formation/fleet_sim.py", "from tsquad_controller.kernel import _LOG_EPS",
     "private name _LOG_EPS"),
    ("tsquad_formation/tsquad_formation/fleet_sim.py",
     "from tsquad_controller import kernel as K\nX = K._LOG_EPS", "private name _LOG_EPS of tsquad_controller.kernel"),
])
def test_a_deliberate_violation_is_reported(tree, path, line, expect):
    f = tree / "src" / path
    f.write_text(f.read_text() + "\n" + line + "\n")
    problems = check_layers.check(tree)
    assert any(expect in p and path.split("/", 1)[1] in p for p in problems), problems
    # and the command fails, as CI needs
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "check_layers.py"), str(tree)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and expect in r.stdout


NODE_MODULES = ["tsquad_dynamics.dynamics_node", "tsquad_controller.controller_node",
                "tsquad_formation.leader_node", "tsquad_formation.formation_node", "tsquad_formation.markers_node",
                "tsquad_bringup.clock_node", "tsquad_bringup.composed_node"]


def test_importing_a_node_module_binds_no_runtime():
    """Importing every node module leaves the message classes unbound and loads no DDS or rclpy."""
    code = ("import importlib, json, sys\n"
            f"for m in {NODE_MODULES!r}: importlib.import_module(m)\n"
            "msg = sys.modules.get('tsquad_msgs_py.msg')\n"
            "print(json.dumps({'bound': bool(msg and msg.is_bound()), "
            "'dds': 'cyclonedds' in sys.modules, 'rclpy': 'rclpy' in sys.modules}))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(r.stdout.strip().splitlines()[-1]) == {"bound": False, "dds": False, "rclpy": False}


def test_the_command_line_builds_its_parser_without_the_heavy_libraries():
    """``tsquad <anything>`` builds the whole parser first: the experiments' libraries (python-control,
    scipy.signal, matplotlib, numba) load only when a command that needs them runs, not at the
    start-up of every command (``tsquad launch`` paid ~2 s for them before it started a node)."""
    heavy = ["control", "scipy.signal", "matplotlib", "numba"]
    code = ("import json, sys\n"
            "from tsquad_bringup.cli import build_parser\n"
            "build_parser().parse_args(['launch', '--scenario', 'x', '--out', 'o'])\n"
            f"print(json.dumps([m for m in {heavy!r} if m in sys.modules]))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(r.stdout.strip().splitlines()[-1]) == []
