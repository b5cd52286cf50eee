"""The MuJoCo plant (issue 32): the generated model, hover, the ground, closed loop, bad vehicle files."""
from pathlib import Path

import numpy as np
import pytest

from tsquad_dynamics import model
from tsquad_dynamics.mujoco_state import qpos_qvel_from_state, state_from_qpos
from tsquad_dynamics.vehicles import load_vehicle
from tsquad_msgs_py.params_file import ConfigError, config_dir

mujoco = pytest.importorskip("mujoco")

from tsquad_dynamics.mujoco_plant import MujocoFleet, MujocoPlant, build_model  # noqa: E402


@pytest.fixture(scope="module")
def thesis():
    return load_vehicle()


def _vehicle_file(tmp_path: Path, **changes) -> Path:
    text = (config_dir() / "quadrotor.yaml").read_text()
    for key, value in changes.items():
        lines = [ln for ln in text.splitlines() if ln.strip().startswith(f"{key}:")]
        assert lines, key
        indent = lines[0][:len(lines[0]) - len(lines[0].lstrip())]
        text = text.replace(lines[0], f"{indent}{key}: {value}")
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


def test_generated_model_has_the_params_mass_and_inertia(thesis):
    m, _ = build_model(thesis, n=3)
    p = thesis.p
    assert m.nbody == 4 and m.nu == 12
    assert np.allclose(m.body_mass[1:], p.m, rtol=1e-12)
    assert np.allclose(m.body_inertia[1:], [p.Ix, p.Iy, p.Iz], rtol=1e-12)
    assert np.allclose(m.body_ipos[1:], 0.0)
    assert np.allclose(m.actuator_ctrlrange, [0.0, p.omega_max ** 2])
    # one rotor a little faster: roll, pitch and yaw accelerations of eq. 3.2 at hover (l b, l d)
    d = mujoco.MjData(m)
    w2 = p.omega_hover ** 2
    d.ctrl[:] = w2
    d.ctrl[3] = 1.01 * w2                     # rotor 4 (+y): +roll, −yaw
    mujoco.mj_forward(m, d)
    assert d.qacc[3] == pytest.approx(p.l * p.b * 0.01 * w2 / p.Ix, rel=1e-9)
    assert d.qacc[5] == pytest.approx(-p.l * p.d * 0.01 * w2 / p.Iz, rel=1e-9)


def test_state_conversion_round_trip():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(50, 12)) * [0.5, 2, 0.5, 2, 1.5, 2, 3, 2, 3, 2, 3, 2]
    qpos, qvel = qpos_qvel_from_state(x)
    assert np.allclose(np.linalg.norm(qpos[:, 3:], axis=1), 1.0)
    back = state_from_qpos(qpos, qvel, x[:, model.PSI] + 0.1)
    assert np.allclose(back, x, atol=1e-12)


def test_hover_with_mg_stays_within_a_millimetre_for_ten_seconds(thesis):
    plant = MujocoPlant(thesis.p, thesis)
    plant.set_command([thesis.p.m * thesis.p.g, 0.0, 0.0, 0.0])
    x0 = np.zeros(12)
    x0[model.Z] = 2.0
    x = plant.advance(x0, 1e-3, 10_000)
    assert np.linalg.norm(x[model.POS] - x0[model.POS]) < 1e-3
    assert np.abs(x[[model.PHI, model.THETA, model.PSI]]).max() < 1e-6


def test_dropped_with_motors_off_comes_to_rest_on_the_ground(thesis):
    fleet = MujocoFleet(thesis, 1)
    x0 = np.zeros(12)
    x0[model.Z] = 0.5
    fleet.set_state(x0[None])
    fleet.set_rotors(np.zeros((1, 4)), np.zeros(1))
    zs = []
    for _ in range(300):                       # 3 s
        fleet.step(10)
        zs.append(fleet.state()[0, model.Z])
    x = fleet.state()[0]
    assert fleet.contact_count() >= 3          # standing on its feet
    assert abs(x[model.Z]) < 2e-3              # the centre of mass at the gear height: z = 0
    assert np.abs(x[model.VEL]).max() < 1e-3 and np.abs(x[[model.DPHI, model.DTHETA, model.DPSI]]).max() < 1e-2
    impact = int(np.argmax(np.asarray(zs) < 0.01))
    assert max(zs[impact:]) < 0.05             # no bounce over 5 cm


def test_near_hover_the_rigid_body_turns_as_eq_3_2(thesis):
    """Same rotor speeds, 0.2 s open loop from hover: MuJoCo's body rates are eq. 3.2's (φ̇, θ̇, ψ̇)."""
    from tsquad_dynamics.plant import HeldInputPlant
    p = thesis.p
    u = model.hover_input(np.zeros(12), p) + np.array([0.01, 0.002, -0.001, 1e-4])
    a, b = HeldInputPlant(p, backend="numpy"), MujocoPlant(p, thesis)
    a.set_command(u)
    b.set_command(u)
    x0 = np.zeros(12)
    x0[model.Z] = 3.0
    xa, xb = a.advance(x0, 1e-3, 200), b.advance(x0, 1e-3, 200)
    w = b.fleet.data.qvel[3:6]
    assert np.allclose(w, xa[[model.DPHI, model.DTHETA, model.DPSI]], rtol=1e-3, atol=1e-6)
    assert np.allclose(xb[model.POS], xa[model.POS], atol=1e-5)


def test_closed_loop_step_on_mujoco_settles_within_five_seconds(tmp_path):
    from tsquad_controller.experiments import step_experiment
    m = step_experiment("original", "mujoco", tmp_path)
    assert m["plant"] == "mujoco"
    assert m["settling_time_s"] < 5.0
    assert m["final_position_error_m"] < 0.01


@pytest.mark.parametrize("key, value, field", [
    ("mass_kg", "0.0", "quad.mass_kg"), ("mass_kg", "-0.1", "quad.mass_kg"),
    ("Iy_kgm2", "0.0", "quad.Iy_kgm2"), ("Iz_kgm2", "-1e-3", "quad.Iz_kgm2"),
    ("omega_max_rad_s", "150.0", "quad.omega_max_rad_s"),     # hover needs ~202 rad/s
])
def test_bad_vehicle_file_is_refused_naming_file_and_field(tmp_path, monkeypatch, key, value, field):
    monkeypatch.setattr("tsquad_dynamics.mujoco_plant.build_model",
                        lambda *a, **k: pytest.fail("MuJoCo reached with a bad vehicle file"))
    path = _vehicle_file(tmp_path, **{key: value})
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert err.value.path == str(path) and err.value.field == field


def test_a_model_mujoco_refuses_names_the_mjcf_and_quotes_mujoco(tmp_path, monkeypatch):
    monkeypatch.setenv("TSQUAD_CACHE_DIR", str(tmp_path / "cache"))
    v = load_vehicle(_vehicle_file(tmp_path, Iz_kgm2="0.05"))     # Iz > Ix + Iy: no rigid body has it
    with pytest.raises(ConfigError) as err:
        build_model(v)
    mjcf = Path(err.value.path)
    assert mjcf.suffix == ".xml" and mjcf.is_file() and str(tmp_path) in str(mjcf)
    assert "MuJoCo refused" in str(err.value) and "inertia" in str(err.value).lower()
    assert str(v.path) in str(err.value)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_ground_constraint_of_the_nonlinear_plant(backend):
    from tsquad_dynamics import compiled
    from tsquad_dynamics.plant import HeldInputPlant
    if backend == "numba" and not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    p = load_vehicle().p
    plant = HeldInputPlant(p, backend=backend, ground=True)
    plant.set_command(np.zeros(4))
    x0 = np.zeros(12)
    x0[model.Z] = 0.5
    x = plant.advance(x0, 1e-3, 2000)            # falls 0.5 m in 0.32 s, then stays
    assert x[model.Z] == 0.0 and np.all(x[model.RATES] == 0.0)
    free = HeldInputPlant(p, backend=backend)    # the default: no ground, as every air-start flight
    free.set_command(np.zeros(4))
    assert free.advance(x0, 1e-3, 2000)[model.Z] < -10.0
    high = x0.copy()
    high[model.Z] = 50.0                         # above the ground the constraint changes nothing
    free.set_command(model.hover_input(np.zeros(12), p) * 1.1)
    plant.set_command(model.hover_input(np.zeros(12), p) * 1.1)
    assert np.array_equal(plant.advance(high, 1e-3, 100), free.advance(high, 1e-3, 100))


def test_compiled_mujoco_paths_equal_the_numpy_ones(thesis):
    from tsquad_controller.closed_loop import make_closed_loop
    from tsquad_controller.references import StepReference
    from tsquad_controller.simulate import simulate
    from tsquad_dynamics import compiled
    if not compiled.AVAILABLE:
        pytest.skip("numba not installed")
    from tsquad_dynamics import mujoco_jit
    from tsquad_dynamics.mujoco_plant import passive_forces
    rng = np.random.default_rng(5)
    qvel, om, force = rng.normal(size=(6, 6)), rng.normal(size=6) * 50, rng.normal(size=(6, 3))
    a, b = np.empty((6, 6)), np.empty((6, 6))
    kft, kfa = np.array([1e-3, 2e-3, 3e-3]), np.array([4e-3, 5e-3, 6e-3])
    passive_forces(qvel, om, kft, kfa, 2e-5, force, a)
    mujoco_jit.fleet_passive(qvel, om, kft, kfa, 2e-5, force, True, b)
    assert np.allclose(a, b, rtol=1e-13, atol=1e-15)
    x = rng.normal(size=(6, 12)) * [0.5, 2, 0.5, 2, 3, 2, 3, 2, 3, 2, 3, 2]
    qpos, qv = qpos_qvel_from_state(x)
    got, yaw = np.empty((6, 12)), x[:, model.PSI] + 0.2
    mujoco_jit.fleet_state(qpos, qv, yaw, got)
    assert np.allclose(got, x, atol=1e-12) and np.array_equal(yaw, got[:, model.PSI])
    runs = [simulate(make_closed_loop("original", "mujoco", backend=be), StepReference(), np.zeros(12), 1.0, 1e-3).x
            for be in ("numpy", "auto")]
    assert np.allclose(runs[0], runs[1], rtol=1e-9, atol=1e-9)


def test_ground_start_scenario_and_its_reference():
    from tsquad_formation.scenario import leader_reference, load_scenario, with_overrides
    sc = with_overrides(load_scenario("x"), starts="ground")
    traj = sc.trajectory
    assert sc.from_ground and sc.planar
    assert np.all(sc.follower_starts[:, 2] == 0.0) and sc.leader_start[2] == 0.0
    h = load_scenario("x").leader_start[2]
    assert traj.takeoff_height == h and traj.takeoff_s == pytest.approx(1.875 * h / 0.5)
    t = np.arange(0.0, sc.duration, 1e-3)
    r = leader_reference(sc, t)
    assert r[0, model.Z] == 0.0 and r[0, model.DZ] == 0.0
    assert np.max(r[t < traj.takeoff_s, model.DZ]) == pytest.approx(0.5, rel=1e-3)     # the climb rate
    assert np.all(np.abs(np.diff(r[:, model.Z])) < 1e-3 * 0.51)                        # continuous: no jump
    land = t >= traj.landing_start_s + traj.landing_s
    assert np.allclose(r[land, model.DZ], -0.1)        # meets z = 0 at the touch-down speed, then goes on
    k = np.argmin(np.abs(t - (traj.landing_start_s + traj.landing_s)))
    assert abs(r[k, model.Z]) < 1e-3
    assert np.allclose(r[(t > traj.takeoff_s) & (t < traj.landing_start_s), model.Z], h)


@pytest.mark.long_sim
@pytest.mark.parametrize("plant", ["nonlinear", "mujoco"])
def test_x_case_ground_to_ground(tmp_path, plant):
    from tsquad_formation.experiment import run_formation
    m = run_formation("x", "original", tmp_path, progress=False, plots=False, starts="ground", plant=plant)
    assert m["landed"] is True and m["starts"] == "ground"
    assert m["touchdown_speed_max_m_s"] < 0.3
    assert m["bounce_max_m"] < 0.05 and m["final_altitude_max_m"] < 0.01
    assert m["radial_error_rms_m"] < 0.05 and m["spacing_error_rms_m"] < 0.05
    assert m["min_separation_m"] >= m["separation_floor_m"]
    assert m["climb_time_s"] < m["takeoff_s"] + 5.0


def test_open_loop_near_hover_the_same_physics(thesis):
    """§3.5's PRBS from hover, 1 s: every state within NRMSE 1e-2 (a sign, unit or frame error is ~1), with
    the rates compared as body rates; ψ is the one over, by the Euler kinematics eq. 3.2 leaves out
    (docs/physics.md): its body rate agrees to 1e-6."""
    from tsquad_controller.experiment_config import load_experiment_config
    from tsquad_dynamics.physics_check import fly_both, rotor_speeds, start_state
    from tsquad_dynamics.validate import nrmse
    cfg = load_experiment_config().validate
    t, omega = rotor_speeds("hover", thesis, cfg)
    xn, xm, rates = fly_both(thesis, start_state("hover"), t, omega, cfg.dt_s)
    body = xm.copy()
    body[:, [model.DPHI, model.DTHETA, model.DPSI]] = rates
    e = dict(zip(model.STATE_NAMES, nrmse(body, xn)))
    assert all(v < 1e-2 for k, v in e.items() if k != "psi"), e
    assert e["dpsi"] < 1e-6 and e["psi"] < 0.1
