"""The launcher designs a fleet's LQR gains once before the nodes start (tsquad_bringup.graph.gain_cache):
every distinct controller configuration lands in the gain cache under the key its node will look up,
so no controller designs (imports python-control) at start-up."""
import shutil

import numpy as np
import pytest

pytestmark = pytest.mark.standalone_only   # no runtime under test (and _prepare pins the standalone one)


def _config(tmp_path, r_quad1: str | None = None):
    from tsquad_msgs_py.params_file import config_dir
    cfg = tmp_path / "config"
    shutil.copytree(config_dir(), cfg)
    if r_quad1 is not None:
        with open(cfg / "nodes" / "controller.yaml", "a") as f:
            f.write(f"/quad1/controller:\n  ros__parameters:\n    controller:\n      R_diag: {r_quad1}\n")
    return cfg


def _key(ctrl) -> str:
    from tsquad_controller import lqr
    return lqr.design_key(ctrl.ts.A, ctrl.ts.B, np.diag(ctrl.cfg.Q), np.diag(ctrl.cfg.R))


def _fleet(cfg):
    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_formation.scenario import load_scenario, with_overrides
    sc = with_overrides(load_scenario("x"), 5)
    return sc, fleet_nodes(sc, sc.path, "original", cfg, "nonlinear", "vehicle")


def test_each_configuration_is_designed_once_under_the_key_its_node_looks_up(tmp_path, monkeypatch):
    from tsquad_bringup.graph.gain_cache import warm_gain_cache
    from tsquad_bringup.graph.metrics import vehicle_controllers
    from tsquad_controller import lqr
    monkeypatch.setenv("TSQUAD_CACHE_DIR", str(tmp_path / "cache"))
    designs = []
    real = lqr._design
    monkeypatch.setattr(lqr, "_design", lambda *a: designs.append(1) or real(*a))
    sc, specs = _fleet(_config(tmp_path, "[4.0, 8.0, 8.0, 4000.0]"))
    written = warm_gain_cache(sc, "original", specs)
    # six vehicles, two configurations (/quad1's own R, everyone else's): two designs, two files
    assert len(designs) == 2 and len(written) == 2
    ctrls = vehicle_controllers(sc, "original", specs)       # what each node is given (fleet description)
    assert {p.stem for p in written} == {_key(c) for c in ctrls}
    assert len(designs) == 2                                 # ... and they were loaded, not designed again
    assert warm_gain_cache(sc, "original", specs) == []      # a second launch writes nothing


def test_off_writes_nothing_and_a_bad_configuration_is_left_to_its_node(tmp_path, monkeypatch):
    from tsquad_bringup.graph.gain_cache import warm_gain_cache
    monkeypatch.setenv("TSQUAD_CACHE_DIR", "off")
    sc, specs = _fleet(_config(tmp_path))
    assert warm_gain_cache(sc, "original", specs) == []
    assert not any(tmp_path.rglob("*.npz"))
    # R not positive definite on /quad1: no exception here (its node refuses it, naming
    # controller.R_diag), and the other vehicles' configuration is still designed
    from tsquad_controller.closed_loop import make_closed_loop
    monkeypatch.setenv("TSQUAD_CACHE_DIR", str(tmp_path / "cache"))
    sc, specs = _fleet(_config(tmp_path / "bad", "[-1.0, 2.0, 2.0, 1000.0]"))
    written = warm_gain_cache(sc, "original", specs)
    assert [p.stem for p in written] == [_key(make_closed_loop("original", plant="nonlinear").controller)]


def test_tsquad_launch_warms_the_cache_before_any_node_starts(tmp_path, monkeypatch):
    from tsquad_bringup.graph import stages
    from tsquad_bringup.graph.prepare import prepare
    from tsquad_bringup.launcher import LaunchOptions
    from tsquad_controller.closed_loop import make_closed_loop
    monkeypatch.setenv("TSQUAD_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(stages, "spawn", lambda *a: pytest.fail("prepare spawned a node"))
    prepare(LaunchOptions("x", followers=2, duration=1.0, runtime="standalone", out=str(tmp_path / "out"),
                          composition="vehicle", quiet=True))
    files = sorted((tmp_path / "cache" / "lqr").glob("*.npz"))
    # config/ defaults for every vehicle: the one design make_closed_loop("original") makes
    assert [p.stem for p in files] == [_key(make_closed_loop("original", plant="nonlinear").controller)]
