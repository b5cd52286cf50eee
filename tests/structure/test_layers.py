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
    # rule 5: the sub-packages of bringup, at module level and in a function
    ("tsquad_bringup/tsquad_bringup/graph/fleet.py", "from tsquad_bringup.net.hosts import attach",
     "tsquad_bringup.graph must not import tsquad_bringup.net"),
    ("tsquad_bringup/tsquad_bringup/graph/stages.py", "def _late():\n    from ..faults import supervisor\n",
     "tsquad_bringup.graph must not import tsquad_bringup.faults"),
    ("tsquad_bringup/tsquad_bringup/faults/spec.py", "from ..net import links",
     "tsquad_bringup.faults must not import tsquad_bringup.net"),
    ("tsquad_bringup/tsquad_bringup/net/links.py", "from tsquad_bringup import launcher",
     "tsquad_bringup.net must not import tsquad_bringup's own modules"),
    ("tsquad_bringup/tsquad_bringup/launcher.py", "from .cli import main",
     "tsquad_bringup's own modules must not import tsquad_bringup.cli"),
    # rule 6: a cycle, also one a function-level import makes
    ("tsquad_formation/tsquad_formation/fleet_comm.py", "def _late():\n    from .fleet_sim import simulate\n",
     "import cycle between 2 modules: tsquad_formation.fleet_comm -> tsquad_formation.fleet_sim"),
    ("tsquad_dynamics/tsquad_dynamics/params.py", "from . import model",
     "import cycle between 2 modules"),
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


def test_a_sub_package_without_a_layer_is_reported(tree):
    (tree / "src/tsquad_bringup/tsquad_bringup/extra").mkdir()
    (tree / "src/tsquad_bringup/tsquad_bringup/extra/__init__.py").write_text("")
    assert any("sub-package tsquad_bringup.extra has no layer" in p for p in check_layers.check(tree))


def test_the_module_graph_follows_relative_late_and_package_imports(tree):
    """The edges rule 6 sees: a relative import to the module it names, ``from P import n`` to
    ``P.n`` when that is a module, else to ``P``; function-level imports count, ``TYPE_CHECKING`` ones not."""
    f = tree / "src/tsquad_bringup/tsquad_bringup/net/links.py"
    f.write_text(f.read_text() + "\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                 "    from ..faults import report\n\n\ndef _late():\n    from ..graph import fleet, hooks\n"
                 "    from tsquad_msgs_py import LOOPBACK_CONFIG\n")
    edges = check_layers.import_graph(tree)["tsquad_bringup.net.links"]
    assert {"tsquad_bringup.graph.fleet", "tsquad_bringup.graph.hooks", "tsquad_msgs_py"} <= set(edges)
    assert "tsquad_bringup.faults.report" not in edges


def test_a_known_cycle_that_is_gone_must_leave_the_list():
    known = check_layers.KNOWN_CYCLES + (frozenset({"tsquad_dynamics.model", "tsquad_dynamics.params"}),)
    problems = check_layers.check(ROOT, known_cycles=known)
    assert problems == [p for p in problems if "no longer occurs" in p] and len(problems) == 1, problems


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
