"""The node parameter tables (docs/parameters.md): the committed page is the generated one, and the
params files the fleet gives its nodes hold only parameters of the node each section names, with
values in range; a bad key or value is reported naming the file and the key."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tsquad_bringup.node_params import NODE_PARAMS_FILES, TABLES, check_config, markdown, node_params_files
from tsquad_msgs_py.params_file import config_dir

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_parameters_page_is_the_generated_one():
    assert (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8") == markdown(), \
        "docs/parameters.md is stale: run python scripts/gen_parameters_md.py"
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_parameters_md.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_node_has_a_section_with_each_of_its_parameters():
    page = markdown()
    for name, table in TABLES.items():
        section = page.split(f"\n## {name} ")[1].split("\n## ")[0]
        assert all(f"| `{s.name}` |" in section for s in table), name


def test_the_config_files_hold_only_declared_parameters_in_range():
    assert [str(e) for e in check_config(config_dir())] == []


def test_every_file_the_fleet_gives_a_node_is_checked():
    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_formation.scenario import load_scenario
    cfg = config_dir()
    checked = set(node_params_files(cfg))
    for composition in ("none", "vehicle"):
        for spec in fleet_nodes(load_scenario("x"), "x", "original", cfg, composition=composition):
            assert {Path(f) for f in spec.params_files} <= checked, (spec.name, NODE_PARAMS_FILES)
    assert cfg / "network.yaml" in checked          # the netns hosts' addition (hosts.py)


@pytest.fixture()
def cfg(tmp_path):
    """A copy of config/ to break on purpose."""
    shutil.copytree(config_dir(), tmp_path / "config")
    return tmp_path / "config"


def _append(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("file, old, new, key, words", [
    ("nodes/formation.yaml", "    rate_hz: 50.0", "    rate_hz: 50.0\n    radus_m: 2.0", "radus_m",
     "not a parameter of formation"),
    ("nodes/formation.yaml", "    rate_hz: 50.0", "    rate_hz: -50.0", "rate_hz", "out of range Min: 0.1"),
    ("nodes/formation.yaml", "delay_compensation: none", "delay_compensation: fast", "delay_compensation",
     "must be one of: none, predict"),
    ("nodes/controller.yaml", "odom_timeout_s: 0.1", "odom_timeout_s: fast", "odom_timeout_s", "expects type double"),
    ("nodes/clock.yaml", "thread_priority: 40", "thread_priority: 140", "thread_priority", "Max: 99"),
    ("controller.yaml", "R_diag: [1.0, 2.0, 2.0, 1000.0]", "R_diag: [1.0, 2.0, 2.0]", "controller.R_diag",
     "needs 4 entries"),
    ("controller.yaml", "R_diag: [1.0, 2.0, 2.0, 1000.0]", "R_diag: [1.0, 2.0, 2.0, -1.0]", "controller.R_diag",
     "entry 3 out of range"),
    ("fleet.yaml", "    world_frame: map", "    world_frame: map\n    wrold_frame: odom", "wrold_frame",
     "not a parameter of dynamics or controller or leader or formation or markers"),
    ("network.yaml", "/**/markers:", "/**/marker:", "/**/marker", "no node is named marker"),
])
def test_a_bad_key_or_value_is_reported_naming_file_and_key(cfg, file, old, new, key, words):
    _append(cfg / file, old, new)
    errors = check_config(cfg)
    assert len(errors) == 1, [str(e) for e in errors]
    e = errors[0]
    assert (Path(e.path), e.field) == (cfg / file, key) and words in str(e), str(e)
