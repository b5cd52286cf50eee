"""Shape parameters changed in flight (formation_node's radius_m, k_att, k_rep)."""
import math

import pytest

from tsquad_formation.logic import reshaped
from tsquad_formation.scenario import load_scenario
from tsquad_msgs_py.params_file import ConfigError


def test_a_new_radius_moves_d_and_keeps_the_sensing_ratio():
    base = load_scenario("x")
    sc = reshaped(base, base, "radius_m", 2.0)
    assert sc.radius == 2.0
    assert sc.spacing == pytest.approx(2 * 2.0 * math.sin(math.pi / 3))     # eq. 5.6, n = 3
    assert sc.sensing_range / sc.spacing == pytest.approx(base.sensing_range / base.spacing)
    assert sc.k_att == base.k_att and sc.leader_start.tolist() == base.leader_start.tolist()
    assert reshaped(sc, base, "radius_m", 0.0).radius == base.radius           # 0: the file's again


@pytest.mark.parametrize("name, value, says", [
    ("radius_m", -1.0, "must be > 0"), ("k_att", 0.0, "must be > 0"), ("k_rep", float("nan"), "must be > 0"),
    ("followers", 5, "cannot change in flight"), ("k_spacing", -0.1, "must be >= 0"),
    ("k_spacing", float("inf"), "must be >= 0"),
])
def test_bad_or_fixed_values_are_refused_by_name(name, value, says):
    base = load_scenario("x")
    with pytest.raises(ConfigError, match=says) as e:
        reshaped(base, base, name, value)
    assert name in str(e.value)


def test_gains_change_alone():
    base = load_scenario("x")
    sc = reshaped(base, base, "k_rep", 2.5)
    assert sc.k_rep == 2.5 and sc.k_att == base.k_att and sc.radius == base.radius
    assert base.k_spacing == 0.0                      # the thesis files: the law as printed
    sc = reshaped(base, base, "k_spacing", 0.3)
    assert sc.k_spacing == 0.3 and sc.k_rep == base.k_rep and sc.spacing == base.spacing


@pytest.mark.long_sim
def test_the_formation_flies_with_a_baseline_controller(tmp_path):
    """`tsquad formation --controller pid`: every vehicle on the cascaded PID, the formation law
    unchanged; the thesis x case still holds its circle (no collision, radial RMS < 5 cm)."""
    import dataclasses
    import json

    from tsquad_formation.experiment import run_formation
    sc = dataclasses.replace(load_scenario("x"), duration=12.0)
    m = run_formation(sc, "original", tmp_path, progress=False, plots=False, controller="pid")
    assert m["controller"] == "pid" and json.loads((tmp_path / "metrics.json").read_text())["controller"] == "pid"
    assert m["radial_error_rms_m"] < 0.05 and m["min_separation_m"] > 0.5 * min(sc.radius, sc.spacing)
