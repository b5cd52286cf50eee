"""The node graph's actuator and odometry models (tsquad_dynamics.disturbances), against their equations."""
import math

import numpy as np
import pytest

from tsquad_dynamics.disturbances import Actuators, Disturbances, OdometrySensor
from tsquad_dynamics.model import hover_input, rotor_speeds_sq
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.uncertainty import OdometryNoise

P = QuadParams()
DT = 0.002


def _thrust_steps(act, n_before, n_after, k=1.2):
    u0 = hover_input(np.zeros(12), P)
    u1 = u0 * np.array([k, 1, 1, 1])
    return [act.step(u0)[0][0] for _ in range(n_before)] + [act.step(u1)[0][0] for _ in range(n_after)]


def test_a_delay_shifts_the_command_by_whole_physics_steps():
    act = Actuators(P, P, motor_lag_s=0.0, delay_s=0.01, dt=DT)      # D = 5 steps
    assert act.D == 5 and act.active
    u = _thrust_steps(act, 3, 10)
    mg = P.m * P.g
    assert u[:3 + 5] == pytest.approx([mg] * 8)                      # the new thrust is not there yet
    assert u[3 + 5:] == pytest.approx([1.2 * mg] * 5)                 # ... and then it is, whole


def test_the_motor_lag_is_first_order_with_its_time_constant():
    tau = 0.02
    act = Actuators(P, P, motor_lag_s=tau, delay_s=0.0, dt=DT)
    mg = P.m * P.g
    u = np.array(_thrust_steps(act, 1, 200))
    a = math.exp(-DT / tau)
    k = np.arange(1, 201)
    # thrust is linear in ω², so it follows w² ← a w² + (1 − a) w²_cmd exactly: 1 − a^k of the step
    np.testing.assert_allclose(u[1:], mg + 0.2 * mg * (1 - a ** k), rtol=1e-12)
    assert abs(u[1 + int(round(tau / DT)) - 1] - (mg + 0.2 * mg * (1 - math.exp(-1)))) < 0.01 * mg


def test_no_lag_and_no_delay_is_the_plain_saturation():
    act = Actuators(P, P, 0.0, 0.0, DT)
    assert not act.active
    u = hover_input(np.zeros(12), P) * np.array([1.1, 1, 1, 1]) + np.array([0, 0.01, -0.01, 0.001])
    ua, om = act.step(u)
    w2 = np.clip(rotor_speeds_sq(u, P), 0, P.omega_max ** 2)
    np.testing.assert_allclose(ua[0], P.b * w2.sum())
    w = np.sqrt(w2)
    assert om == pytest.approx(w[0] - w[1] + w[2] - w[3])


def test_odometry_noise_has_its_sigma_and_a_constant_bias_per_vehicle():
    sigma = np.array([0.0] * 6 + [0.01, 0.0, 0.02, 0.0, 0.0, 0.0])
    d = Disturbances(odometry=OdometryNoise(sigma=tuple(sigma), bias=tuple(sigma), rate_hz=100.0))
    s1, s2 = OdometrySensor(d, 1, 200.0), OdometrySensor(d, 2, 200.0)
    x = np.zeros(12)
    m = np.array([s1.measure(x, k * 0.01) for k in range(20000)])
    e = m - s1.bias
    assert e[:, 6].std() == pytest.approx(0.01, rel=0.03) and e[:, 8].std() == pytest.approx(0.02, rel=0.03)
    assert np.all(e[:, [0, 7, 10]] == 0)
    assert not np.allclose(s1.bias, s2.bias)                          # each vehicle its own draw
    assert np.allclose(OdometrySensor(d, 1, 200.0).bias, s1.bias)     # seeded: reproducible
