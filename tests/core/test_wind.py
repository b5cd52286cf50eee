"""Wind and uncertainty models (issue 11): Dryden statistics, drag, gusts, config, defaults off."""
import math
from dataclasses import replace

import numpy as np
import pytest

from tsquad_dynamics import wind as W
from tsquad_dynamics.disturbances import disturbances_for, load_disturbances
from tsquad_dynamics.plant import HeldInputPlant
from tsquad_dynamics.uncertainty import ParamErrors, lag_factor
from tsquad_msgs_py.params_file import ConfigError


def _acf(x, lag):
    """Autocorrelation (normalised) of (batch, S) samples at an integer lag, pooled over the batch."""
    x = x - x.mean()
    return float(np.mean(x[:, :-lag] * x[:, lag:]) / np.mean(x * x))


@pytest.mark.parametrize("dt", [0.05, 0.2])
def test_dryden_variance_and_correlation_time_match_sigma_and_L_over_V(dt):
    sigma = np.array([3.0, 2.0, 1.5])
    L = np.array([36.0, 36.0, 5.0])
    V = 5.0
    f = W.DrydenFilters.make(sigma, L, V, dt)
    u = f.sample(int(400.0 / dt), np.random.default_rng(1), batch=150)     # 60 000 s of turbulence
    std = u.reshape(-1, 3).std(axis=0)
    np.testing.assert_allclose(std, sigma, rtol=0.04)
    # longitudinal: R_u(τ) = σ² exp(−V τ / L): e^-1 at τ = L/V (the correlation time)
    lag = int(round(L[0] / V / dt))
    assert abs(_acf(u[:, :, 0], lag) - math.exp(-1.0)) < 0.03
    # lateral/vertical: R(ξ) = σ² (1 − ξ/2L) e^{−ξ/L}: e^-1/2 at ξ = L, 0 at ξ = 2L
    for c in (1, 2):
        lag = int(round(L[c] / V / dt))
        assert abs(_acf(u[:, :, c], lag) - 0.5 * math.exp(-1.0)) < 0.03
        assert abs(_acf(u[:, :, c], 2 * lag)) < 0.03


def test_low_altitude_forms_meet_the_medium_altitude_values_at_1000_ft():
    sigma, L = W.low_altitude_dryden(1000 * W.FT, W.W20_PRESETS["moderate"])
    np.testing.assert_allclose(sigma, sigma[2], rtol=1e-9)        # isotropic at 1000 ft
    np.testing.assert_allclose(L, 1000 * W.FT, rtol=1e-9)
    s5, L5 = W.low_altitude_dryden(5.0, W.W20_PRESETS["moderate"])
    assert s5[2] == pytest.approx(0.1 * 30 * W.KNOT)               # σ_w = 0.1 W20
    assert L5[2] == pytest.approx(5.0) and s5[0] > s5[2] and L5[0] > 7 * L5[2]
    with pytest.raises(ValueError, match="altitude_m"):
        W.low_altitude_dryden(-1.0, 1.0)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_constant_wind_drag_is_minus_Kw_times_air_relative_velocity(params, backend):
    """A level vehicle at hover thrust in a constant wind: the initial acceleration is K_w v_w / m
    and it ends drifting with the air (terminal ground speed = wind speed, time constant m/K_w)."""
    K_w = np.array([0.25, 0.3, 0.2])
    v_w = np.array([4.0, -2.0, 0.0])
    p = W.with_drag(params, K_w)
    plant = HeldInputPlant(p, backend=backend)
    x0 = np.zeros(12)
    F = W.drag_force(K_w, v_w)
    x1 = plant.advance(x0, 1e-3, 1, force=F)
    np.testing.assert_allclose(x1[[7, 9]] / 1e-3, K_w[:2] * v_w[:2] / p.m, rtol=2e-3)
    x = plant.advance(x0, 1e-2, 3000, force=F)            # 30 s ≫ m / K_w ≈ 2 s
    np.testing.assert_allclose(x[[7, 9]], v_w[:2], rtol=1e-5)
    assert plant.advance(x0, 1e-3, 100, force=None) == pytest.approx(plant.advance(x0, 1e-3, 100))


def test_one_cosine_gust_has_its_peak_and_length():
    g = W.Gust(start_s=2.0, length_m=20.0, amplitude_m_s=(3.0, 0.0, -1.0))
    V = 5.0
    t = np.arange(0, 10, 1e-3)
    v = g.velocity(t, V)
    k = np.argmax(v[:, 0])
    assert v[k, 0] == pytest.approx(3.0, abs=1e-6) and v[k, 2] == pytest.approx(-1.0, abs=1e-6)
    assert t[k] == pytest.approx(2.0 + 10.0 / V, abs=1e-3)               # peak at x = d_m
    on = t[v[:, 0] > 0]
    assert on[0] == pytest.approx(2.0, abs=2e-3) and on[-1] == pytest.approx(2.0 + 20.0 / V, abs=2e-3)
    cfg = W.WindConfig(enabled=True, gusts=(g,), rate_hz=1000.0)
    w, dt = W.wind_velocity(cfg, 10.0, np.random.default_rng(0))
    assert w[0, :, 0].max() == pytest.approx(3.0, abs=1e-4) and np.all(w[0, :len(t)][t < 2.0] == 0)


def test_wind_field_rotates_turbulence_into_the_mean_wind_and_is_seeded():
    cfg = W.WindConfig(enabled=True, mean_m_s=(0.0, 6.0, 0.0), w20_m_s=W.W20_PRESETS["light"])
    a, _ = W.wind_velocity(cfg, 600.0, np.random.default_rng(3), batch=4)
    b, _ = W.wind_velocity(cfg, 600.0, np.random.default_rng(3), batch=4)
    np.testing.assert_array_equal(a, b)
    sigma, _ = W.low_altitude_dryden(cfg.altitude_m, cfg.w20_m_s)
    np.testing.assert_allclose(a[..., 1].mean(), 6.0, atol=0.5)
    # longitudinal (along the mean wind, world y) carries σ_u, vertical σ_w
    assert a[..., 1].std() == pytest.approx(sigma[0], rel=0.15)
    assert a[..., 2].std() == pytest.approx(sigma[2], rel=0.1)


def test_shipped_config_is_all_off_and_presets_turn_only_the_wind_on():
    d = load_disturbances()
    assert not d.active and not d.wind.enabled
    m = disturbances_for("moderate")
    assert m.wind.enabled and m.wind.w20_m_s == pytest.approx(15.433, abs=1e-3)
    assert replace(m, wind=d.wind) == d


def test_bad_disturbance_values_name_the_field(tmp_path):
    f = tmp_path / "d.yaml"
    f.write_text("/**:\n  ros__parameters:\n    drag: {model: sails}\n")
    with pytest.raises(ConfigError, match="drag.model"):
        load_disturbances(f)
    f.write_text("/**:\n  ros__parameters:\n    wind: {gust_start_s: [1.0], gust_length_m: [5.0], "
                 "gust_amplitude_m_s: [1.0]}\n")
    with pytest.raises(ConfigError, match="gust_amplitude_m_s"):
        load_disturbances(f)
    with pytest.raises(ConfigError, match="neither a wind preset"):
        disturbances_for("hurricane")


def test_parameter_errors_and_actuator_models(params):
    q = ParamErrors(mass=0.3, inertia=-0.1, thrust_factor=0.05).apply(params)
    assert q.m == pytest.approx(1.3 * params.m) and q.Iz == pytest.approx(0.9 * params.Iz)
    assert q.b == pytest.approx(1.05 * params.b) and q.l == params.l
    with pytest.raises(ValueError, match="mass"):
        ParamErrors(mass=-1.0).apply(params)
    assert lag_factor(0.0, 1e-3) == 0.0 and lag_factor(0.02, 1e-3) == pytest.approx(math.exp(-0.05))


def test_formation_wind_is_off_by_default_and_compiled_matches_numpy():
    from tsquad_formation.fleet_sim import simulate
    from tsquad_formation.scenario import load_scenario

    sc = load_scenario("x")
    a, b = simulate(sc), simulate(sc, wind=W.WindConfig(enabled=False))
    np.testing.assert_array_equal(a.pos, b.pos)                 # a disabled wind is no wind at all
    short = replace(sc, duration=0.4)
    for corr in ("shared", "independent"):
        w = replace(disturbances_for("moderate").wind, correlation=corr, mean_m_s=(3.0, 0.0, 0.0))
        fast, slow = simulate(short, wind=w, backend="numba"), simulate(short, wind=w, backend="numpy")
        np.testing.assert_allclose(fast.pos, slow.pos, atol=1e-9)
        still = simulate(short)
        moved = np.abs(fast.pos[-1] - still.pos[-1]).max(axis=1)
        assert np.all(moved > 1e-3)                             # every vehicle feels the wind
        spread = np.ptp(fast.pos[-1] - still.pos[-1], axis=0).max()
        assert (spread < 1e-3) == (corr == "shared")            # shared field: pushed alike
