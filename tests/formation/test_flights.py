"""Formation flights on the nonlinear plant: the thesis cases, polygons, repulsion, backends, CLI."""
import dataclasses
import json

import numpy as np
import pytest

from tsquad_formation import fleet_sim
from tsquad_formation.experiment import compare_formation, run_formation
from tsquad_formation.fleet_sim import simulate
from tsquad_formation.formation_metrics import formation_errors, formation_metrics
from tsquad_formation.scenario import THESIS_CASES, load_scenario, with_overrides


@pytest.mark.parametrize("ops", ["original", "uniform"])
@pytest.mark.parametrize("case", THESIS_CASES)
def test_thesis_case_converges_without_near_miss(case, ops):
    sc = load_scenario(case)
    m = formation_metrics(simulate(sc, ops))
    assert m["radial_error_rms_m"] < 0.05
    assert m["spacing_error_rms_m"] < 0.05
    assert m["min_separation_m"] >= 0.5 * min(sc.radius, sc.spacing)
    assert m["settle_time_s"] < 10.0
    assert m["leader_tracking_rms_m"] < 0.2


def test_state_feedforward_is_worse_than_reference_feedforward():
    # eq. 5.3 read literally (x_0 = leader state) lets the followers' own lag pile up in
    # the offset while the leader moves; feeding forward the leader's reference removes it
    sc = load_scenario("xy")
    ref = formation_metrics(simulate(sc, "original"))
    st = formation_metrics(simulate(dataclasses.replace(sc, feedforward="state"), "original"))
    assert ref["radial_error_rms_m"] < 0.01 < st["radial_error_rms_m"]


@pytest.mark.parametrize("n", [6, 12])
def test_planar_start_converges_to_regular_polygon(hover_scenario, n):
    sc = with_overrides(hover_scenario(40.0), followers=n)
    assert sc.planar and np.allclose(sc.follower_starts[:, 2], sc.leader_start[2])
    r = simulate(sc, "original")
    radial, spacing = formation_errors(r.pos, sc.radius, sc.spacing)
    assert np.abs(radial[-1]).max() < 0.01
    assert np.abs(spacing[-1]).max() < 0.03
    rel = r.pos[-1, 1:] - r.pos[-1, 0]
    gaps = np.diff(np.sort(np.arctan2(rel[:, 1], rel[:, 0])), append=np.nan)
    gaps[-1] = 2 * np.pi - np.nansum(gaps[:-1])
    np.testing.assert_allclose(gaps, 2 * np.pi / n, atol=0.03)
    assert formation_metrics(r)["min_separation_m"] >= 0.5 * min(sc.radius, sc.spacing)


def test_follower_inside_repulsion_zone_is_pushed_out(hover_scenario):
    base = hover_scenario(30.0)
    starts = base.follower_starts.copy()
    starts[2] = starts[0] + [0.6, 0.0, 0.0]        # 0.6 m from follower 1: deep inside d = 2.6 m
    sc = dataclasses.replace(base, follower_starts=starts)
    r = simulate(sc, "uniform")
    d13 = np.linalg.norm(r.pos[:, 1] - r.pos[:, 3], axis=1)
    assert d13.min() >= 0.6 - 1e-3                   # never closer than at the start
    assert abs(d13[-1] - sc.spacing) < 0.02          # and ends at d
    radial, spacing = formation_errors(r.pos, sc.radius, sc.spacing)
    assert np.abs(spacing[-1]).max() < 0.02 and np.abs(radial[-1]).max() < 0.02


def test_far_start_is_rate_limited(hover_scenario):
    base = hover_scenario(3.0)
    starts = base.follower_starts.copy()
    starts[0] = [30.0, 0.0, 2.0]                     # 29 m from the leader
    r = simulate(dataclasses.replace(base, follower_starts=starts), "original")
    step = np.linalg.norm(r.ref_pos[:, 1] - r.pos[:, 1], axis=1)
    assert step.max() <= base.max_step + 1e-6
    speed = np.abs(r.vel[:, 1]).max()
    assert speed < 3.0                               # m/s: no violent dash


def test_numba_and_numpy_backends_agree(hover_scenario):
    # the numpy backend is the reference: follower_offsets + ClosedLoop(backend="numpy") for the
    # dynamics (numpy PDC-LQR and plant), so this checks the compiled offset law, references
    # and dynamics; ~200x slower, hence the short flight
    sc = dataclasses.replace(load_scenario("xyz"), duration=0.4)
    a = simulate(sc, "original", backend="numba")
    b = simulate(sc, "original", backend="numpy")
    np.testing.assert_allclose(a.pos, b.pos, atol=1e-9)
    np.testing.assert_allclose(a.ref_pos, b.ref_pos, atol=1e-9)
    assert np.abs(a.pos[-1] - a.pos[0]).max() > 1e-3          # the vehicles did move


def test_numpy_backend_uses_numpy_dynamics(monkeypatch):
    from tsquad_controller import closed_loop as cl_mod

    used = []
    real = cl_mod.ClosedLoop.step

    def spy(self, *a, **kw):
        used.append(self.backend)
        return real(self, *a, **kw)

    monkeypatch.setattr(cl_mod.ClosedLoop, "step", spy)
    sc = dataclasses.replace(load_scenario("x"), duration=0.01)
    simulate(sc, "original", backend="numpy")
    assert used and set(used) == {"numpy"}


def test_numba_and_numpy_backends_agree_with_coincident_and_planar_followers(hover_scenario):
    base = hover_scenario(0.2)
    starts = base.follower_starts.copy()
    starts[1] = starts[0]                                # followers 1 and 2 on top of each other
    starts[2, 2] += 0.3                                  # follower 3 above the leader's plane
    sc = dataclasses.replace(base, follower_starts=starts, planar=True)
    a = simulate(sc, "original", backend="numba")
    b = simulate(sc, "original", backend="numpy")
    np.testing.assert_allclose(a.ref_pos, b.ref_pos, atol=1e-9)
    np.testing.assert_allclose(a.pos, b.pos, atol=1e-9)
    # the coincident pair is pushed apart: the lower index along +x, the other along -x
    assert a.ref_pos[0, 1, 0] > a.pos[0, 1, 0] and a.ref_pos[0, 2, 0] < a.pos[0, 2, 0]


def test_verlet_kdtree_path_matches_all_pairs(hover_scenario, monkeypatch):
    sc = with_overrides(hover_scenario(4.0), followers=60)
    # 60 followers is above BRUTE_FORCE_MAX: force the all-pairs baseline explicitly
    monkeypatch.setattr(fleet_sim, "BRUTE_FORCE_MAX", 10_000)
    brute = simulate(sc, "original")
    assert brute.neighbour_rebuilds == 0                 # all pairs, no k-d tree
    monkeypatch.setattr(fleet_sim, "BRUTE_FORCE_MAX", 10)
    tree = simulate(sc, "original")
    assert tree.neighbour_rebuilds >= 1
    assert tree.neighbour_rebuilds >= 2                  # rebuilt after the first list expired
    np.testing.assert_allclose(tree.pos, brute.pos, atol=1e-9)


class _NanAfter:
    """A leader trajectory that holds its start and turns NaN from ``t_bad`` s on."""

    def __init__(self, start, t_bad, duration):
        self.start, self.t_bad, self.duration = np.asarray(start, dtype=float), t_bad, duration

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        pos = np.broadcast_to(self.start, t.shape + (3,)).copy()
        pos[t >= self.t_bad] = np.nan
        return pos, np.zeros_like(pos), np.zeros_like(pos)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_divergence_raises_with_time_and_vehicle(hover_scenario, backend):
    base = hover_scenario(2.0)
    sc = dataclasses.replace(base, trajectory=_NanAfter(base.leader_start, 0.3, 2.0),
                             duration=2.0 if backend == "numba" else 0.5)
    with pytest.raises(FloatingPointError, match=r"t = 0\.3[0-9]* s: vehicle 0 \(the leader\)"):
        simulate(sc, "original", backend=backend)
    starts = base.follower_starts.copy()
    starts[1, 0] = np.nan
    with pytest.raises(FloatingPointError, match=r"t = 0\.000 s: vehicle 2 \(follower 2\)"):
        simulate(dataclasses.replace(base, follower_starts=starts, duration=0.1), "original", backend=backend)
    starts = base.follower_starts.copy()
    starts[0, 0] = 1e200                             # r_0i^2 overflows: the offset law gives NaN
    with np.errstate(all="ignore"), pytest.raises(FloatingPointError, match=r"vehicle 1 \(follower 1\)"):
        simulate(dataclasses.replace(base, follower_starts=starts, duration=0.1), "original", backend=backend)


def test_cli_reports_divergence_with_nonzero_exit(tmp_path, hover_scenario, monkeypatch, capsys):
    from tsquad_bringup.cli import main
    from tsquad_formation import experiment

    base = hover_scenario(2.0)
    bad = dataclasses.replace(base, trajectory=_NanAfter(base.leader_start, 0.5, 2.0))
    monkeypatch.setattr(experiment, "load_scenario", lambda _: bad)
    code = main(["formation", "--scenario", "x", "--out", str(tmp_path), "--no-plots", "--no-progress"])
    assert code == 3
    err = capsys.readouterr().err
    assert "simulation diverged" in err and "t = 0.5" in err and "vehicle 0" in err
    assert not (tmp_path / "metrics.json").exists()


def test_short_run_metrics_are_null_with_a_reason(hover_scenario, tmp_path):
    base = hover_scenario(3.0)
    starts = base.follower_starts.copy()
    starts[0] = [30.0, 0.0, 2.0]                     # never settles in 3 s
    sc = dataclasses.replace(base, follower_starts=starts)
    m = formation_metrics(simulate(sc, "original"))
    for key in ("radial_error_rms_m", "spacing_error_rms_m", "ripple", "radial_error_max_m", "spacing_error_max_m"):
        assert m[key] is None
    assert "no samples in the window t >= 5 s" in m["metrics_window_note"]
    assert m["min_separation_m"] > 0 and np.isfinite(m["leader_tracking_rms_m"]) and m["settle_time_s"] == np.inf
    m2 = run_formation(sc, "original", tmp_path, progress=False)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["settle_time_s"] is None and saved["radial_error_rms_m"] is None   # null: never settled / no window
    assert saved["metrics_window_note"] == m2["metrics_window_note"]
    assert (tmp_path / "errors.png").stat().st_size > 0


def test_metrics_json_writes_inf_as_null_like_the_other_experiments(tmp_path, hover_scenario):
    base = hover_scenario(6.0)
    starts = base.follower_starts.copy()
    starts[0] = [30.0, 0.0, 2.0]                     # never settles in 6 s: settle_time_s = inf
    sc = dataclasses.replace(base, follower_starts=starts)
    m = run_formation(sc, "original", tmp_path, progress=False, plots=False, csv=False)
    assert m["settle_time_s"] == np.inf
    text = (tmp_path / "metrics.json").read_text()
    assert '"inf"' not in text and "Infinity" not in text
    saved = json.loads(text)
    assert saved["settle_time_s"] is None and saved["radial_error_rms_m"] == pytest.approx(m["radial_error_rms_m"])


def test_cli_runs_the_valid_scenario_file(tmp_path, scenario_text):
    from tsquad_bringup.cli import main

    path = tmp_path / "ok.yaml"
    path.write_text(scenario_text)
    assert main(["formation", "--scenario", str(path), "--out", str(tmp_path / "o"), "--no-plots",
                 "--no-progress"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["duration_s"] == pytest.approx(6.0) and m["radial_error_rms_m"] is not None
    short = tmp_path / "short.yaml"
    short.write_text(scenario_text.replace("dwell_s: 3.0", "dwell_s: 1.0"))
    assert main(["formation", "--scenario", str(short), "--out", str(tmp_path / "s"), "--no-plots",
                 "--no-progress"]) == 2


def test_deterministic(hover_scenario):
    sc = with_overrides(hover_scenario(2.0), followers=5)
    a, b = simulate(sc, "original"), simulate(sc, "original")
    assert np.array_equal(a.pos, b.pos)


@pytest.mark.long_sim
def test_run_formation_writes_outputs(tmp_path):
    m = run_formation("sine", "uniform", tmp_path, progress=False)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m", "leader_tracking_rms_m",
                "settle_time_s", "ripple"):
        assert saved[key] == pytest.approx(m[key])
    for f in ("path_3d.png", "views.png", "snapshot_01.png", "snapshot_08.png", "errors.png", "trajectories.csv"):
        assert (tmp_path / f).stat().st_size > 0
    csv = np.loadtxt(tmp_path / "trajectories.csv", delimiter=",", skiprows=1)
    assert set(np.unique(csv[:, 1])) == {0, 1, 2, 3}
    assert csv.shape[0] == 4 * round(30.0 * 50)


def test_cli_followers_and_radius(tmp_path):
    from tsquad_bringup.cli import main

    assert main(["formation", "--scenario", "x", "--ops", "original", "--followers", "5", "--radius", "2.0",
                 "--out", str(tmp_path), "--no-plots", "--no-progress"]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["followers"] == 5 and m["radius_m"] == 2.0
    assert m["spacing_m"] == pytest.approx(4.0 * np.sin(np.pi / 5))
    assert main(["formation", "--scenario", "x", "--followers", "0", "--out", str(tmp_path), "--no-plots"]) == 2


def test_compare_rows(tmp_path):
    rows = compare_formation(tmp_path, cases=("x",), plots=False)
    assert [(r["scenario"], r["ops"]) for r in rows] == [("x", "original"), ("x", "uniform")]
