"""The anchored offset law (docs/formation.md "Anchored law"): the formation in independent gusts,
the per-node class against the offline loops, compiled = numpy, the refusals."""
import dataclasses

import numpy as np
import pytest

from tsquad_formation import fleet_kernel
from tsquad_formation.fleet_sim import simulate
from tsquad_formation.formation_metrics import formation_metrics
from tsquad_formation.logic import FollowerLaw, follower_reference
from tsquad_formation.offsets import anchor_gain, anchored_slots, follower_offset
from tsquad_formation.scenario import load_scenario
from tsquad_msgs_py.params_file import ConfigError

needs_numba = pytest.mark.skipif(not fleet_kernel.AVAILABLE, reason="numba not installed")


def _loop(kind):
    from tsquad_controller.closed_loop import make_closed_loop
    return make_closed_loop("original", kind=kind)


def _gusty(case, law, kind, duration=15.0, seed=0):
    """``case`` for ``duration`` s in independent moderate turbulence (docs/robustness.md §5)."""
    from tsquad_dynamics.disturbances import disturbances_for
    wind = dataclasses.replace(disturbances_for("moderate").wind, correlation="independent", seed=seed)
    sc = dataclasses.replace(load_scenario(case), law=law, duration=duration)
    return formation_metrics(simulate(sc, "original", wind=wind, closed_loop=_loop(kind))), sc


@needs_numba
@pytest.mark.long_sim
def test_the_anchored_law_holds_the_formation_in_independent_gusts():
    """Issue 34 item 3 on a short flight (x case, 15 s, independent moderate turbulence): with pdc_i
    and the anchored law, radial and spacing RMS < 10 cm and min separation ≥ 0.5·min(R, d); the
    law as printed with the thesis's PDC in the same gusts is metres off (the breakup it fixes)."""
    m, sc = _gusty("x", "anchored", "pdc_i")
    assert m["radial_error_rms_m"] < 0.10 and m["spacing_error_rms_m"] < 0.10, m
    assert m["min_separation_m"] >= 0.5 * min(sc.radius, sc.spacing)
    printed, _ = _gusty("x", "thesis", "pdc")
    assert printed["radial_error_rms_m"] > 0.5, printed


def test_pdc_i_followers_with_the_printed_law_are_refused():
    sc = dataclasses.replace(load_scenario("x"), law="thesis", duration=6.0)
    with pytest.raises(ValueError, match="anchored"):
        simulate(sc, "original", closed_loop=_loop("pdc_i"))


def _spread_starts():
    """The x case's followers on the circle at 90°, 190°, 330° (a 140° arc: one pair 30 cm too far)."""
    sc = load_scenario("x")
    ang = np.radians([90.0, 190.0, 330.0])
    return sc.leader_start + np.stack([sc.radius * np.cos(ang), sc.radius * np.sin(ang), np.zeros(3)], axis=1)


@needs_numba
@pytest.mark.parametrize("law, k_spacing", [("anchored", 0.0), ("anchored", 0.3), ("thesis", 0.3)])
def test_compiled_and_numpy_loops_agree(hover_scenario, law, k_spacing):
    """The anchored law and the spacing spring, compiled (``fleet_kernel``) against the numpy loop
    (``offsets.anchored_slots`` / ``follower_offsets`` with ``potentials.spacing_spring_force``)."""
    sc = hover_scenario(duration=6.0, law=law, k_spacing=k_spacing, follower_starts=_spread_starts())
    a = simulate(sc, "original", backend="numba")
    b = simulate(sc, "original", backend="numpy")
    np.testing.assert_allclose(a.pos, b.pos, atol=1e-9)
    np.testing.assert_allclose(a.ref_pos, b.ref_pos, atol=1e-9)


def test_the_anchored_update_is_the_printed_law_at_the_slot():
    """Eq. A1–A2: each slot moves by γ of the printed law's step evaluated at p_0 + s_i, with the
    neighbours where they are measured; on the regular polygon (F = 0) the slots stay put."""
    sc = load_scenario("x")
    rng = np.random.default_rng(3)
    p0 = np.array([1.0, 0.0, 2.0])
    P = p0 + rng.normal(size=(3, 3))
    slots = P - p0 + rng.normal(size=(3, 3)) * 0.2
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    g = anchor_gain(1.0, 100.0)
    assert g == pytest.approx(1 - np.exp(-0.01))
    new = anchored_slots(slots, P, p0, pairs, sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau, g, sc.max_step)
    for i in range(3):
        js = [j for j in range(3) if j != i]
        o = follower_offset(p0 + slots[i], p0, P[js], sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau,
                            sc.max_step, index=i, neighbour_indices=js)
        np.testing.assert_allclose(new[i], slots[i] + g * (o - slots[i]), atol=1e-12)
    ang = 2 * np.pi * np.arange(3) / 3
    ring = np.stack([sc.radius * np.cos(ang), sc.radius * np.sin(ang), np.zeros(3)], axis=1)
    np.testing.assert_allclose(anchored_slots(ring, p0 + ring, p0, pairs, sc.radius, sc.spacing, sc.k_att,
                                              sc.k_rep, sc.tau, g, sc.max_step), ring, atol=1e-12)


def test_the_node_class_runs_the_offline_update():
    """``logic.FollowerLaw`` (what formation_node and the graph's twin call) on three ticks equals
    ``anchored_slots`` at the formation rate; with ``law: thesis`` it is ``follower_reference``."""
    sc = dataclasses.replace(load_scenario("x"), law="anchored")
    rng = np.random.default_rng(5)
    states = np.zeros((4, 12))
    states[:, [6, 8, 10]] = np.array([1.0, 0.0, 2.0]) + rng.normal(size=(4, 3))
    law = FollowerLaw()
    slots = states[1:, [6, 8, 10]] - states[0, [6, 8, 10]]
    g = anchor_gain(sc.anchor_time_s, sc.formation_rate_hz)
    for k in range(3):
        r = law.reference(sc, states[1], states[0], [states[2], states[3]], None, index=1,
                          neighbour_indices=[2, 3], t_ns=k * 10_000_000)
        slots = anchored_slots(slots, states[1:, [6, 8, 10]], states[0, [6, 8, 10]], np.array([[0, 1], [0, 2],
                               [1, 2]]), sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau, g, sc.max_step,
                               order=np.array([1, 2, 3]))
        np.testing.assert_allclose(r[[6, 8, 10]], states[0, [6, 8, 10]] + slots[0], atol=1e-12)
    thesis = dataclasses.replace(sc, law="thesis")
    args = (thesis, states[1], states[0], [states[2], states[3]], None)
    np.testing.assert_array_equal(FollowerLaw().reference(*args, index=1, neighbour_indices=[2, 3]),
                                  follower_reference(*args, index=1, neighbour_indices=[2, 3]))


@needs_numba
@pytest.mark.parametrize("law, k_spacing", [("anchored", 0.0), ("anchored", 0.3), ("thesis", 0.3)])
def test_over_an_ideal_network_it_is_the_undelayed_flight(hover_scenario, law, k_spacing):
    """Zero delay and loss, every message at the physics rate: the network kernel's anchored law
    (its slots from each receiver's views) and spring are the fleet kernel's, to rounding (``own − p_0``
    there is the slot plus one rounding error)."""
    from tsquad_formation import delay
    from tsquad_formation.fleet_sim import DT
    sc = hover_scenario(duration=6.0, law=law, k_spacing=k_spacing, follower_starts=_spread_starts())
    ideal = delay.CommSettings(odom_hz=1 / DT, pose_hz=1 / DT, reference_hz=1 / DT, formation_hz=None,
                               compensation="none")
    a = simulate(sc, "original")
    b = simulate(sc, "original", comm=ideal)
    np.testing.assert_allclose(b.pos, a.pos, atol=1e-9)
    np.testing.assert_allclose(b.ref_pos, a.ref_pos, atol=1e-9)


def test_a_bad_law_is_refused_naming_the_field(tmp_path, scenario_text):
    p = tmp_path / "s.yaml"
    p.write_text(scenario_text.replace("    k_att: 1.0\n", "    k_att: 1.0\n    law: slots\n"))
    with pytest.raises(ConfigError, match=r"s\.yaml.*law"):
        load_scenario(p)
    p.write_text(scenario_text.replace("    k_att: 1.0\n", "    k_att: 1.0\n    law: anchored\n    anchor_time_s: 0\n"))
    with pytest.raises(ConfigError, match="anchor_time_s"):
        load_scenario(p)
    p.write_text(scenario_text.replace("    k_att: 1.0\n", "    k_att: 1.0\n    law: anchored\n"))
    assert load_scenario(p).law == "anchored" and load_scenario("x").law is None


def test_the_command_flies_the_formation_defaults_unless_told(tmp_path, scenario_text):
    """``tsquad formation`` with no flag flies config/experiments.yaml ``formation.*`` (pdc_i, anchored,
    k_spacing 0.3); a scenario file's own ``law`` / ``k_spacing`` and the flags win; pdc_i with the
    law as printed is refused (exit 2, naming the anchored law)."""
    import json

    from tsquad_bringup.cli import main
    from tsquad_controller.experiment_config import load_formation_defaults
    d = load_formation_defaults()
    path = tmp_path / "s.yaml"
    path.write_text(scenario_text)

    def fly(name, *flags, scenario=path):
        assert main(["formation", "--scenario", str(scenario), "--out", str(tmp_path / name), "--no-plots",
                     "--no-progress", *flags]) == 0
        return json.loads((tmp_path / name / "metrics.json").read_text())

    m = fly("default")
    assert (m["controller"], m["law"], m["k_spacing"]) == (d.controller, d.law, d.k_spacing)
    m = fly("thesis", "--controller", "pdc", "--law", "thesis", "--spacing-spring", "0")
    assert "controller" not in m and "law" not in m and m["k_spacing"] == 0.0
    own = tmp_path / "own.yaml"
    own.write_text(scenario_text.replace("    k_att: 1.0\n", "    k_att: 1.0\n    law: thesis\n    k_spacing: 0.0\n"))
    m = fly("own", "--controller", "pdc", scenario=own)
    assert "law" not in m and m["k_spacing"] == 0.0
    assert main(["formation", "--scenario", str(own), "--out", str(tmp_path / "bad"), "--no-plots",
                 "--no-progress"]) == 2                                # pdc_i (default) with the file's thesis law
