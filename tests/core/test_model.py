"""The nonlinear model (eq. 3.2-3.3, docs/readings.md §2)."""
import numpy as np

from tsquad_dynamics.model import (
    DZ,
    PHI,
    f,
    hover_input,
    inputs_from_speeds_sq,
    rotor_speeds_sq,
    saturate,
    saturate_one,
)


def test_hover_speed_matches_eq_3_18(params):
    # ω_eq = sqrt(m g / 4 b) ≈ 202 rad/s (docs/readings.md §2)
    assert abs(params.omega_hover - np.sqrt(0.486 * 9.81 / (4 * 2.923e-5))) < 1e-9
    assert 201 < params.omega_hover < 203


def test_hover_is_an_equilibrium(params):
    x = np.zeros((1, 12))
    x[0, [6, 8, 10]] = (1.0, -2.0, 3.0)      # anywhere, any yaw
    x[0, 4] = 0.7
    xdot = f(x, hover_input(x, params), params)
    assert np.abs(xdot).max() < 1e-12


def test_mixing_round_trip(params):
    rng = np.random.default_rng(1)
    w2 = rng.uniform(100.0, 300.0, size=(20, 4)) ** 2
    u = inputs_from_speeds_sq(w2, params)
    assert np.allclose(rotor_speeds_sq(u, params), w2, rtol=1e-12)


def test_saturation_clips_rotor_speeds(params):
    u = np.array([[100.0, 0, 0, 0], [params.m * params.g, 5.0, 0, 0]])
    u_app, _ = saturate(u, params)
    w2 = rotor_speeds_sq(u_app, params)
    assert np.all(w2 >= -1e-9) and np.all(w2 <= params.omega_max ** 2 * (1 + 1e-12))
    # 100 N exceeds 4 b ω_max² ≈ 19.1 N: thrust is capped there
    assert abs(u_app[0, 0] - 4 * params.b * params.omega_max ** 2) < 1e-9
    # a rotor cannot spin backwards: the large roll input is reduced
    assert 0 < u_app[1, 1] < 5.0


def test_one_command_saturation_equals_the_batched_one(params):
    """The plant node's per-command saturation is the batched law, bitwise: inside the rotor
    limits, with rotors clipped at 0 and at ω_max, and at the hover input."""
    rng = np.random.default_rng(7)
    hover = params.m * params.g
    u = np.column_stack([rng.uniform(0.0, 3 * hover, 400), rng.normal(0, 2.0, 400),
                         rng.normal(0, 2.0, 400), rng.normal(0, 0.2, 400)])
    u[0] = (hover, 0.0, 0.0, 0.0)
    u_app, om = saturate(u, params)
    clipped = 0
    for k in range(u.shape[0]):
        ua, o = saturate_one(u[k], params)
        assert ua == tuple(u_app[k]) and o == om[k], k
        clipped += not np.allclose(u_app[k], u[k], rtol=1e-9, atol=1e-12)
    assert 50 < clipped < 390          # both regimes were exercised


def test_free_fall_and_thrust_direction(params):
    x = np.zeros((2, 12))
    x[1, PHI] = 0.3
    u = np.zeros((2, 4))
    u[:, 0] = 2 * params.m * params.g
    xdot = f(x, u, params)
    assert abs(xdot[0, DZ] - params.g) < 1e-12           # 2 g up − g
    # rolled right (φ > 0): thrust tilts towards −y (eq. 3.2, ÿ term − sφ cψ)
    assert xdot[1, 9] < 0 and abs(xdot[1, 9] + np.sin(0.3) * 2 * params.g) < 1e-9
    zero = f(x[:1], np.zeros((1, 4)), params)
    assert abs(zero[0, DZ] + params.g) < 1e-12           # no thrust: free fall


def test_batch_equals_single(params):
    rng = np.random.default_rng(2)
    x = rng.normal(size=(5, 12)) * 0.3
    u = hover_input(x, params) + rng.normal(size=(5, 4)) * 0.05
    batch = f(x, u, params)
    for i in range(5):
        assert np.allclose(f(x[i], u[i], params), batch[i], rtol=0, atol=1e-14)


def test_drag_opposes_motion_both_directions(params):
    x = np.zeros((2, 12))
    x[0, 1], x[1, 1] = 2.0, -2.0               # roll rate ±2 rad/s
    xdot = f(x, hover_input(x, params), params)
    assert xdot[0, 1] < 0 < xdot[1, 1]
    assert abs(xdot[0, 1] + xdot[1, 1]) < 1e-12
