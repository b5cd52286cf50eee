"""Each node's logic through an executor in one process: publish inputs, spin, assert outputs."""
import math

import numpy as np
import pytest
from helpers import CapturingLogger, spin_until

QUAD = ["--params-file", "config/quadrotor.yaml"]


def _cfg(*names):
    from tsquad_msgs_py.params_file import config_dir
    out = []
    for n in names:
        out += ["--params-file", str(config_dir() / n)]
    return out


def capture(node):
    cap = CapturingLogger(node.get_logger())
    node._impl._logger = cap
    if hasattr(node, "warner"):
        node.warner.logger = cap
    return cap


def _plant_case():
    """Table 3.4's vehicle, a tilted moving state and a command off hover, and the numpy plant's
    5 RK4 steps of 2 ms from it: (p, x, u, x after)."""
    from tsquad_dynamics import model
    from tsquad_dynamics.params import load_quad_params
    from tsquad_dynamics.plant import HeldInputPlant
    p = load_quad_params()
    x = np.array([0.1, 0.3, -0.2, 0.1, 0.5, -0.2, 1.0, 0.5, 2.0, -0.3, 3.0, 0.2])
    u = model.hover_input(x, p) + np.array([0.5, 0.01, -0.02, 0.003])
    a = HeldInputPlant(p, backend="numpy")
    a.set_command(u)
    return p, x, u, a.advance(x, 0.002, 5)


def test_held_plant_matches_core_rk4():
    """The compiled held-input RK4 equals rk4_step + model.derivatives (the core) step for step."""
    from tsquad_dynamics import model
    from tsquad_dynamics.compiled import AVAILABLE as NUMBA
    from tsquad_dynamics.plant import HeldInputPlant
    p, x, u, xa = _plant_case()
    if NUMBA:
        b = HeldInputPlant(p, backend="numba")
        b.set_command(u)
        np.testing.assert_allclose(b.advance(x, 0.002, 5), xa, rtol=0, atol=1e-12)
    # and the numpy path is f() with the saturated input held
    from tsquad_dynamics.integrate import rk4_step
    ref = x.copy()
    for _ in range(5):
        ref = rk4_step(lambda s: model.f(s[None, :], u[None, :], p)[0], ref, 0.002)
    np.testing.assert_allclose(xa, ref, atol=1e-12)


def test_plant_flies_the_numpy_rk4_while_the_compiled_one_loads_then_switches():
    """The dynamics node loads the compiled plant on a thread (its start-up): steps taken before it is
    loaded are the numpy RK4, after it the numba one, equal to 1e-12 either way."""
    from tsquad_dynamics.compiled import AVAILABLE as NUMBA
    from tsquad_dynamics.plant import HeldInputPlant
    p, x, u, want = _plant_case()
    plant = HeldInputPlant(p)
    plant.set_command(u)
    if not NUMBA:
        assert plant.warm_in_background() is None and plant.active_backend == "numpy"
        np.testing.assert_array_equal(plant.advance(x, 0.002, 5), want)
        return
    ready = plant.warm_in_background()
    if not ready.is_set():           # usually: loading takes a few hundred ms
        assert plant.active_backend == "numpy"
    assert ready.wait(60) and plant.active_backend == "numba"
    np.testing.assert_allclose(plant.advance(x, 0.002, 5), want, rtol=0, atol=1e-12)
    slow = HeldInputPlant(p)
    slow._warm = __import__("threading").Event()     # still loading: the numpy path, bit for bit
    slow.set_command(u)
    np.testing.assert_array_equal(slow.advance(x, 0.002, 5), want)


def test_dynamics_node_frozen_then_flies_and_drops_bad_commands(rt_args):
    rt = rt_args("-r", "__ns:=/quad5", *_cfg("quadrotor.yaml", "fleet.yaml"), "-p", "initial_position:=[1.0, 2.0, 3.0]")
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import Odometry, WrenchStamped
    dyn = DynamicsNode()
    cap = capture(dyn)
    probe = rt.Node("probe")
    got = []
    probe.create_subscription(Odometry, "/quad5/odom", lambda m: got.append(m), 50)
    cmd = probe.create_publisher(WrenchStamped, "/quad5/cmd_wrench", 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(dyn)
    ex.add_node(probe)
    assert spin_until(ex, lambda: len(got) >= 5)
    first = got[-1]
    assert first.header.frame_id == "map" and first.child_frame_id == "quad5/base_link"
    np.testing.assert_allclose(convert.odometry_to_state(first)[[6, 8, 10]], [1, 2, 3])   # frozen
    now = lambda: probe.get_clock().now().nanoseconds  # noqa: E731
    arm, mg = dyn.p.l, dyn.p.m * dyn.p.g
    bad = convert.command_to_wrench([mg, 0, 0, 0], arm, now(), "quad5/base_link")
    bad.wrench.force.z = float("nan")
    # the command subscription keeps only the latest message (depth 1): one at a time
    for i, m in enumerate([bad, convert.command_to_wrench([mg, 0, 0, 0], arm, now(), "wrong_frame"),
                           convert.command_to_wrench([mg, 0, 0, 0], arm, now() - 5_000_000_000, "quad5/base_link")]):
        cmd.publish(m)
        assert spin_until(ex, lambda: dyn.gate.dropped >= i + 1)
    assert not dyn.commanded
    text = cap.text("warning")
    assert "NaN/inf" in text and "frame_id 'wrong_frame'" in text and "stale stamp" in text
    cmd.publish(convert.command_to_wrench([mg * 1.2, 0, 0, 0], arm, now(), "quad5/base_link"))
    assert spin_until(ex, lambda: dyn.commanded)
    n0 = len(got)
    assert spin_until(ex, lambda: len(got) >= n0 + 20)
    z = convert.odometry_to_state(got[-1])[10]
    assert z > 3.0 + 1e-4          # 1.2 m g thrust: climbing


def test_dynamics_node_broadcasts_tf_to_whoever_listens(rt_args):
    """/tf (world -> body frame at the pose rate) reaches a listener that arrives after the node
    started; while nobody listens nothing is published (ROS tools, RViz)."""
    rt = rt_args("-r", "__ns:=/quad4", *_cfg("quadrotor.yaml", "fleet.yaml"),
                 "-p", "initial_position:=[1.0, -2.0, 3.0]")
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_msgs_py.msg import PoseStamped, TFMessage
    dyn = DynamicsNode()
    probe = rt.Node("probe")
    poses, tfs, sent = [], [], []
    real = dyn.tf_pub.publish
    dyn.tf_pub.publish = lambda m: sent.append(1) or real(m)
    probe.create_subscription(PoseStamped, "/quad4/pose", poses.append, 50)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(dyn)
    ex.add_node(probe)
    assert spin_until(ex, lambda: len(poses) >= 5)
    assert sent == []                                   # no /tf reader: nothing published
    probe.create_subscription(TFMessage, "/tf", tfs.append, 50)
    assert spin_until(ex, lambda: len(tfs) >= 3)
    t = tfs[-1].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ("map", "quad4/base_link")
    assert (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == (1.0, -2.0, 3.0)


def test_controller_tracks_holds_and_falls_back_to_hover_thrust(rt_args):
    rt = rt_args("-r", "__ns:=/quad6", *_cfg("quadrotor.yaml", "controller.yaml", "fleet.yaml"),
                 "-p", "odom_timeout_s:=0.1", "-p", "reference_timeout_s:=0.2")
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, WrenchStamped
    ctl = ControllerNode()
    cap = capture(ctl)
    probe = rt.Node("probe")
    cmds = []
    probe.create_subscription(WrenchStamped, "/quad6/cmd_wrench", lambda m: cmds.append(m), 50)
    odom = probe.create_publisher(Odometry, "/quad6/odom", 10)
    ref = probe.create_publisher(MultiDOFJointTrajectory, "/quad6/reference", 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(ctl)
    ex.add_node(probe)
    assert spin_until(ex, lambda: odom.get_subscription_count() >= 1 and ref.get_subscription_count() >= 1)
    now = lambda: probe.get_clock().now().nanoseconds  # noqa: E731
    x = np.zeros(12)
    x[[6, 8, 10]] = [0.0, 0.0, 2.0]
    # 1. no reference yet: hover hold at the current position -> exactly the hover thrust
    odom.publish(convert.state_to_odometry(x, now(), "map", "quad6/base_link"))
    assert spin_until(ex, lambda: len(cmds) >= 1)
    u = convert.wrench_to_command(cmds[-1], ctl.p.l)
    np.testing.assert_allclose(u, [ctl.p.m * ctl.p.g, 0, 0, 0], atol=1e-9)
    assert ctl.holding and "holding hover" in cap.text("warning")
    # 2. a reference 1 m up: the command equals PDCController.control
    r = x.copy()
    r[10] = 3.0
    ref.publish(convert.reference_to_trajectory(r, now(), "map"))
    # the reference is read at the next odometry (controller_node's TickInputs); it has arrived once
    # draining finds it (on rclpy the executor's callback already stored it)
    assert spin_until(ex, lambda: ctl.inputs.drain() >= 1 or len(ctl.logic.refs.items) >= 1)
    assert len(ctl.logic.refs.items) == 1
    t = now()
    odom.publish(convert.state_to_odometry(x, t, "map", "quad6/base_link"))
    n0 = len(cmds)
    assert spin_until(ex, lambda: len(cmds) > n0)
    expect = ctl.logic.ctrl.control(x[None, :], r[None, :])[0]
    np.testing.assert_allclose(convert.wrench_to_command(cmds[-1], ctl.p.l), expect, atol=1e-9)
    assert cmds[-1].header.stamp.sec * 10**9 + cmds[-1].header.stamp.nanosec == t   # answers that odometry
    assert not ctl.holding
    # 3. bad odometry is dropped (NaN, wrong frame, stale): no command for it
    bad = convert.state_to_odometry(x, now(), "map", "quad6/base_link")
    bad.pose.pose.position.x = float("inf")
    n0 = len(cmds)
    odom.publish(bad)
    odom.publish(convert.state_to_odometry(x, now(), "odom_of_someone_else", "quad6/base_link"))
    odom.publish(convert.state_to_odometry(x, now() - 3_000_000_000, "map", "quad6/base_link"))
    assert spin_until(ex, lambda: ctl.odom_gate.dropped >= 3)
    assert "NaN/inf" in cap.text() and "is not 'map'" in cap.text() and "stale" in cap.text()
    # 4. odometry stops: the watchdog commands the level hover thrust and says so
    assert spin_until(ex, lambda: ctl.blind, timeout=3.0)
    assert spin_until(ex, lambda: len(cmds) > n0)
    np.testing.assert_allclose(convert.wrench_to_command(cmds[-1], ctl.p.l), [ctl.p.m * ctl.p.g, 0, 0, 0])
    assert "no fresh odometry" in cap.text("warning")
    # 5. it resumes when odometry returns
    odom.publish(convert.state_to_odometry(x, now(), "map", "quad6/base_link"))
    assert spin_until(ex, lambda: not ctl.blind)
    assert "odometry is back" in cap.text("info")


def test_leader_node_publishes_the_scenario_reference(rt_args):
    rt = rt_args("-r", "__ns:=/quad0", "-p", "scenario:=x", "-p", "rate_hz:=50.0")
    from tsquad_formation.leader_node import LeaderNode
    from tsquad_formation.scenario import leader_reference
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory
    lead = LeaderNode()
    probe = rt.Node("probe")
    got = []
    probe.create_subscription(MultiDOFJointTrajectory, "/quad0/reference", lambda m: got.append(m), 50)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(lead)
    ex.add_node(probe)
    assert spin_until(ex, lambda: len(got) >= 3)
    m = got[-1]
    t = (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec - lead.t0_ns) / 1e9
    np.testing.assert_allclose(convert.trajectory_to_reference(m), leader_reference(lead.sc, t), atol=1e-9)
    assert m.header.frame_id == "map"


def test_formation_node_applies_the_offset_law(rt_args):
    rt = rt_args("-r", "__ns:=/quad1", "-p", "scenario:=x", "-p", "index:=1", "-p", "rate_hz:=50.0")
    from tsquad_formation.formation_node import FormationNode
    from tsquad_formation.logic import follower_reference
    from tsquad_formation.scenario import leader_reference
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, PoseStamped
    node = FormationNode()
    probe = rt.Node("probe")
    # the leader's odometry (feed-forward), the followers' pose (position and yaw)
    pubs = {k: probe.create_publisher(Odometry if k == 0 else PoseStamped, f"/quad{k}/odom" if k == 0
                                      else f"/quad{k}/pose", 10) for k in range(4)}
    lref_pub = probe.create_publisher(MultiDOFJointTrajectory, "/quad0/reference", 10)
    got = []
    probe.create_subscription(MultiDOFJointTrajectory, "/quad1/reference", lambda m: got.append(m), 50)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(probe)
    assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()))
    states = np.zeros((4, 12))
    states[0, [6, 8, 10]] = [1.0, 0.0, 2.0]
    states[1, [6, 8, 10]] = [0.5, -1.4, 2.0]
    states[2, [6, 8, 10]] = [0.1, 1.2, 2.0]
    states[3, [6, 8, 10]] = [1.2, -0.9, 2.0]     # too close to follower 1: repulsion
    lr = leader_reference(node.sc, 1.0)
    now = lambda: probe.get_clock().now().nanoseconds  # noqa: E731
    t = now()
    for k, p in pubs.items():
        p.publish(convert.state_to_odometry(states[k], t, "map", f"quad{k}/base_link") if k == 0
                  else convert.state_to_pose_stamped(states[k], t, "map"))
    lref_pub.publish(convert.reference_to_trajectory(lr, t, "map"))
    assert spin_until(ex, lambda: any(convert.ns_from_stamp(m.header.stamp) > t for m in got))
    r = convert.trajectory_to_reference(got[-1])
    expect = follower_reference(node.sc, states[1], states[0], [states[2], states[3]], lr)
    np.testing.assert_allclose(r, expect, atol=1e-9)


def test_markers_node_draws_vehicles_circle_and_trails(rt_args):
    rt = rt_args("-p", "scenario:=x", "-p", "rate_hz:=20.0")
    from tsquad_formation.markers_node import MarkersNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MarkerArray, PoseStamped
    node = MarkersNode()
    probe = rt.Node("probe")
    pub = probe.create_publisher(PoseStamped, "/quad0/pose", 10)
    got = []
    probe.create_subscription(MarkerArray, "/markers", lambda m: got.append(m), 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(probe)
    x = np.zeros(12)
    x[[6, 8, 10]] = [1, 0, 2]

    def fed():
        pub.publish(convert.state_to_pose_stamped(x, probe.get_clock().now().nanoseconds, "map"))
        return got and {m.ns for m in got[-1].markers} >= {"vehicles", "trails", "formation_circle"}
    assert spin_until(ex, fed)
    circle = [m for m in got[-1].markers if m.ns == "formation_circle"][0]
    d = [math.dist((p.x, p.y, p.z), (1, 0, 2)) for p in circle.points]
    np.testing.assert_allclose(d, 1.5, atol=1e-9)


@pytest.mark.parametrize("module,args,needle", [
    ("tsquad_dynamics.dynamics_node", ["-p", "physics_rate_hz:=-5.0"], "physics_rate_hz"),
    ("tsquad_dynamics.dynamics_node", ["-p", "quad.mass_kg:=-1.0"], "quad.mass_kg"),
    ("tsquad_controller.controller_node", ["-p", "controller.R_diag:=[1.0, 2.0]"], "controller.R_diag"),
    ("tsquad_formation.formation_node", ["-p", "index:=7"], "index"),
])
def test_malformed_parameter_stops_the_node_naming_it(rt_args, module, args, needle):
    import importlib
    rt = rt_args(*args)
    from tsquad_msgs_py.params_file import ConfigError
    mod = importlib.import_module(module)
    cls = [v for k, v in vars(mod).items() if k.endswith("Node") and isinstance(v, type) and k != "Node"
           and v.__module__ == module][0]
    with pytest.raises((ConfigError, rt.ParameterError, ValueError)) as ei:
        cls()
    assert needle in str(ei.value)


def test_malformed_scenario_names_file_and_field(rt_args, tmp_path):
    bad = tmp_path / "bad.yaml"
    from tsquad_msgs_py.params_file import config_dir
    text = (config_dir() / "scenarios" / "x.yaml").read_text().replace("radius_m: 1.5", "radius_m: -1.5")
    bad.write_text(text)
    rt_args("-p", f"scenario:={bad}")
    from tsquad_formation.leader_node import LeaderNode
    from tsquad_msgs_py.params_file import ConfigError
    with pytest.raises(ConfigError) as ei:
        LeaderNode()
    assert "bad.yaml" in str(ei.value) and "radius_m" in str(ei.value)


def test_dynamics_node_flies_in_the_configured_wind(rt_args, tmp_path):
    """A steady 3 m/s east wind (config/disturbances.yaml with the wind on, no turbulence): at hover
    thrust the vehicle drifts downwind, with the drag force K_w·v_w of the offline model."""
    import yaml

    from tsquad_msgs_py.params_file import config_dir
    doc = yaml.safe_load((config_dir() / "disturbances.yaml").read_text())
    w = doc["/**"]["ros__parameters"]["wind"]
    w.update(enabled=True, mean_m_s=[3.0, 0.0, 0.0], w20_m_s=0.0)
    f = tmp_path / "steady_wind.yaml"
    f.write_text(yaml.safe_dump(doc))
    rt = rt_args("-r", "__ns:=/quad7", *_cfg("quadrotor.yaml", "fleet.yaml"), "-p", "initial_position:=[0.0, 0.0, 2.0]",
                 "-p", f"disturbances:={f}", "-p", "wait_for_command:=false")
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import Odometry
    dyn = DynamicsNode()
    assert dyn.wind is not None and dyn.wind.on
    K = float(dyn.wind.K_w[0])
    np.testing.assert_allclose(dyn.wind.force(1.0), [K * 3.0, 0.0, 0.0])        # −K_w (0 − v_w) at rest
    probe = rt.Node("probe")
    got = []
    probe.create_subscription(Odometry, "/quad7/odom", lambda m: got.append(m), 50)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(dyn)
    ex.add_node(probe)
    assert spin_until(ex, lambda: len(got) >= 30)
    s = [convert.odometry_to_state(m) for m in got]
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in got])
    ax = np.polyfit(t - t[0], [x[6] for x in s], 2)[0] * 2                        # x(t) ≈ a t²/2
    assert ax == pytest.approx(K * 3.0 / dyn.plant.p.m, rel=0.2)                  # F = m a, downwind


@pytest.mark.parametrize("law", ["pid", "lqr_hover"])
def test_controller_node_flies_the_baseline_laws(rt_args, law):
    """control_law:=pid|lqr_hover: the node's command equals the baseline's own control (the offline
    studies' controller), and Q/R retuning is refused for the PID, which has no LQR design."""
    rt = rt_args("-r", "__ns:=/quad8", *_cfg("quadrotor.yaml", "controller.yaml", "fleet.yaml"),
                 "-p", f"control_law:={law}")
    from tsquad_controller.baselines import PIDController
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_controller.pdc import PDCController
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, WrenchStamped
    ctl = ControllerNode()
    assert isinstance(ctl.logic.ctrl, PIDController if law == "pid" else PDCController)
    if law == "pid":
        assert ctl.logic.ctrl.dt == pytest.approx(0.01)                 # integrates at the 100 Hz odometry rate
        r = ctl.set_parameters([rt.Parameter("controller.R_diag", value=[2.0, 4.0, 4.0, 2000.0])])[0]
        assert not r.successful and "pid" in r.reason
        assert list(ctl.get_parameter("controller.R_diag").value) == [1.0, 2.0, 2.0, 1000.0]    # not set
    else:
        assert ctl.logic.ctrl.ops.size == 1                             # one model, at hover
    probe = rt.Node("probe")
    cmds = []
    probe.create_subscription(WrenchStamped, "/quad8/cmd_wrench", lambda m: cmds.append(m), 50)
    odom = probe.create_publisher(Odometry, "/quad8/odom", 10)
    ref = probe.create_publisher(MultiDOFJointTrajectory, "/quad8/reference", 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(ctl)
    ex.add_node(probe)
    assert spin_until(ex, lambda: odom.get_subscription_count() >= 1 and ref.get_subscription_count() >= 1)
    now = lambda: probe.get_clock().now().nanoseconds  # noqa: E731
    x = np.zeros(12)
    x[[6, 8, 10]] = [0.0, 0.0, 2.0]
    r = x.copy()
    r[10] = 3.0
    ref.publish(convert.reference_to_trajectory(r, now(), "map"))
    assert spin_until(ex, lambda: ctl.inputs.drain() >= 1 or len(ctl.logic.refs.items) >= 1)   # see above
    twin = (PIDController(ctl.logic.ctrl.p, ctl.logic.ctrl.cfg) if law == "pid" else ctl.logic.ctrl)
    odom.publish(convert.state_to_odometry(x, now(), "map", "quad8/base_link"))
    assert spin_until(ex, lambda: len(cmds) >= 1)
    u = convert.wrench_to_command(cmds[-1], ctl.p.l)
    np.testing.assert_allclose(u, twin.control(x[None, :], r[None, :])[0], atol=1e-9)
    assert u[0] > ctl.p.m * ctl.p.g                                      # 1 m below the reference: climb


def test_dynamics_node_reports_noisy_odometry_and_lags_its_rotors(rt_args, tmp_path):
    """disturbances with odometry noise, a motor lag and a delay: the published odometry scatters with
    the configured σ around the true state, and the node integrates through the actuator model."""
    import yaml

    from tsquad_msgs_py.params_file import config_dir
    doc = yaml.safe_load((config_dir() / "disturbances.yaml").read_text())
    body = doc["/**"]["ros__parameters"]
    body["odometry"]["sigma"] = [0.0] * 10 + [0.01, 0.0]               # z only, 1 cm
    body["actuator"].update(motor_lag_s=0.02, delay_s=0.01)
    f = tmp_path / "noisy.yaml"
    f.write_text(yaml.safe_dump(doc))
    rt = rt_args("-r", "__ns:=/quad9", *_cfg("quadrotor.yaml", "fleet.yaml"), "-p", "initial_position:=[0.0, 0.0, 2.0]",
                 "-p", f"disturbances:={f}")
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import Odometry, WrenchStamped
    dyn = DynamicsNode()
    assert dyn.sensor is not None and dyn.actuators is not None and dyn.actuators.D == 5
    probe = rt.Node("probe")
    got = []
    probe.create_subscription(Odometry, "/quad9/odom", lambda m: got.append(m), 200)
    cmd = probe.create_publisher(WrenchStamped, "/quad9/cmd_wrench", 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(dyn)
    ex.add_node(probe)
    assert spin_until(ex, lambda: len(got) >= 60)                     # frozen (no command yet): true z = 2
    z = np.array([convert.odometry_to_state(m)[10] for m in got[-60:]])
    assert np.all(dyn.x[10] == 2.0) and (z - 2.0 - dyn.sensor.bias[10]).std() == pytest.approx(0.01, rel=0.35)
    now = lambda: probe.get_clock().now().nanoseconds  # noqa: E731
    cmd.publish(convert.command_to_wrench([dyn.p.m * dyn.p.g * 1.3, 0, 0, 0], dyn.p.l, now(), "quad9/base_link"))
    assert spin_until(ex, lambda: dyn.commanded)
    assert spin_until(ex, lambda: dyn.x[10] > 2.0 + 1e-4, timeout=5.0)  # 1.3 m g through the actuators: climbing
    # the first command counts as held before (the sweep's convention); the lag and delay act on changes
    assert dyn.plant.u_applied[0] == pytest.approx(dyn.p.m * dyn.p.g * 1.3)


def test_formation_node_listens_only_to_neighbours_in_reach(rt_args):
    """Issue 13: /fleet/poses decides whose 50 Hz pose the node subscribes to (hysteresis margin m);
    the reference still equals the law over every neighbour, because the far ones add nothing."""
    rt = rt_args("-r", "__ns:=/quad1", "-p", "scenario:=x", "-p", "followers:=8", "-p", "index:=1",
                 "-p", "neighbour_margin_m:=0.5")
    from tsquad_formation.formation_node import FormationNode
    from tsquad_formation.logic import follower_reference
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, PoseStamped, TFMessage
    node = FormationNode()
    reach = min(node.sc.spacing, node.sc.sensing_range)
    assert node.nbset.margin == 0.5
    probe = rt.Node("probe")
    poses = {k: probe.create_publisher(PoseStamped, f"/quad{k}/pose", 10) for k in range(1, 9)}
    lead = probe.create_publisher(Odometry, "/quad0/odom", 10)
    summary = probe.create_publisher(TFMessage, "/fleet/poses", 10)
    got = []
    probe.create_subscription(MultiDOFJointTrajectory, "/quad1/reference", lambda m: got.append(m), 50)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(probe)
    assert spin_until(ex, lambda: summary.get_subscription_count() >= 1 and poses[1].get_subscription_count() >= 1)
    states = np.zeros((9, 12))
    states[:, 10] = 2.0
    states[0, 6] = 1.0                                    # the leader
    states[1, [6, 8]] = (1.0, -1.5)                       # this follower
    states[2, [6, 8]] = (1.0 + 0.8 * reach, -1.5)         # in reach
    states[3, [6, 8]] = (1.0, -1.5 + reach + 0.3)         # within reach + m: listened to, no force
    for k in range(4, 9):
        states[k, [6, 8]] = (20.0 + k, 20.0)              # far away

    def publish_summary():
        t = probe.get_clock().now().nanoseconds
        summary.publish(convert.states_to_tf_message(states, t, [f"quad{k}/base_link" for k in range(9)], "map"))
    # the node's pose subscriptions, and what DDS says of them for the followers no other node listens to
    # (other nodes of this process's earlier tests may still hold readers of /quad2/pose, /quad3/pose)
    held = lambda: {int(ns.rsplit("quad", 1)[1]) for ns in node._nb_subs}  # noqa: E731
    matched = lambda: {k for k, p in poses.items() if k >= 4 and p.get_subscription_count() >= 1}  # noqa: E731
    listened = lambda: held() if held() & {4, 5, 6, 7, 8} == matched() else None  # noqa: E731

    def fed(want):              # the summary keeps coming, as markers_node's does at 10 Hz
        publish_summary()
        return listened() == want
    assert spin_until(ex, lambda: fed({2, 3})), (held(), matched())
    seen = node.nbset.violations          # the first summary may find 2 in reach (the starts are elsewhere)
    t = probe.get_clock().now().nanoseconds
    lead.publish(convert.state_to_odometry(states[0], t, "map", "quad0/base_link"))
    for k, p in poses.items():
        p.publish(convert.state_to_pose_stamped(states[k], t, "map"))
    assert spin_until(ex, lambda: publish_summary() or any(convert.ns_from_stamp(m.header.stamp) > t for m in got))
    assert listened() == {2, 3}
    expect = follower_reference(node.sc, states[1], states[0], list(states[2:]), None,
                                index=1, neighbour_indices=list(range(2, 9)))
    np.testing.assert_array_equal(convert.trajectory_to_reference(got[-1]), convert.trajectory_to_reference(
        convert.reference_to_trajectory(expect, 0, "map")))
    # follower 6 comes within reach + m, follower 3 leaves beyond reach + 2m: the subscriptions follow
    states[6, [6, 8]] = (1.0 - reach - 0.2, -1.5)
    states[3, [6, 8]] = (1.0, -1.5 + reach + 1.5)
    assert spin_until(ex, lambda: fed({2, 6})), (held(), matched())
    assert node.nbset.violations == seen              # 6 was picked up before it came within reach


def test_dynamics_node_on_sim_time_catches_up_a_clock_that_skipped_ticks(rt_args):
    """A plant out of lock-step may see /clock skip ticks (the clock does not wait for it): it publishes
    every tick of its grid up to the new time, each stamped on its tick and integrated like single steps
    (free fall from rest: z = z0 - g t^2 / 2 with the thrust at zero, eq. 3.2)."""
    rt = rt_args("-r", "__ns:=/quad7", *_cfg("quadrotor.yaml", "fleet.yaml"), "-p", "use_sim_time:=true",
                 "-p", "initial_position:=[0.0, 0.0, 10.0]")
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py import msg as M
    dyn = DynamicsNode()
    probe = rt.Node("probe")
    got = []
    probe.create_subscription(M.Odometry, "/quad7/odom", lambda m: got.append(m), 100)
    clock = probe.create_publisher(M.Clock, "/clock", 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(dyn)
    ex.add_node(probe)
    assert spin_until(ex, lambda: clock.get_subscription_count() >= 1 and dyn.odom_pub.get_subscription_count() >= 1)

    def tick(t_ns):
        c = M.Clock()
        c.clock.sec, c.clock.nanosec = divmod(t_ns, 1_000_000_000)
        clock.publish(c)

    dt = dyn.tick_ns
    tick(0)
    assert spin_until(ex, lambda: len(got) >= 1)
    cmd = probe.create_publisher(M.WrenchStamped, "/quad7/cmd_wrench", 10)
    assert spin_until(ex, lambda: cmd.get_subscription_count() >= 1)
    cmd.publish(convert.command_to_wrench([0.0, 0, 0, 0], dyn.p.l, 0, "quad7/base_link"))   # rotors off
    # the plant reads a command at its next step (on the standalone runtime nothing runs on arrival):
    # here it is read as soon as it is there, so the seven ticks below all fly it
    assert spin_until(ex, lambda: (dyn.inputs.drain(), dyn.commanded)[1])
    tick(7 * dt + dt // 2)                        # seven ticks at once, and not on the grid
    assert spin_until(ex, lambda: len(got) >= 8)
    stamps = [convert.ns_from_stamp(m.header.stamp) for m in got]
    assert stamps == [k * dt for k in range(8)]
    g = dyn.p.g
    for k, m in enumerate(got):
        z = convert.odometry_to_state(m)[10]
        assert z == pytest.approx(10.0 - 0.5 * g * (k * dt / 1e9) ** 2, abs=1e-6), k


def test_plant_and_controller_say_compiled_code_ready_only_once_it_is_loaded(rt_args):
    """The second line the launcher waits for after a respawn (supervisor._up): the plant's and the
    controller's compiled code loaded, so their first lock-step answer does not wait for it."""
    rt = rt_args("-r", "__ns:=/quad27", *_cfg("quadrotor.yaml", "controller.yaml", "fleet.yaml"),
                 "-p", "use_sim_time:=true")
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_msgs_py.nodekit import READY_MARK
    ctl, dyn = ControllerNode(), DynamicsNode()
    caps = {"ctl": capture(ctl), "dyn": capture(dyn)}
    ex = rt.SingleThreadedExecutor()
    ex.add_node(ctl)
    ex.add_node(dyn)
    seen = {}

    def check():        # what each node had loaded when its line came
        for k, loaded in (("ctl", ctl.logic.ctrl.compile_finished), ("dyn", lambda: dyn.plant.wait_warm(0))):
            if k not in seen and READY_MARK in caps[k].text("info"):
                seen[k] = loaded()
        return len(seen) == 2
    assert spin_until(ex, check, timeout=40.0), caps["ctl"].text("info") + caps["dyn"].text("info")
    assert seen == {"ctl": True, "dyn": True}
    assert caps["ctl"].text("info").count(READY_MARK) == 1 and caps["dyn"].text("info").count(READY_MARK) == 1


def test_controller_says_endpoints_matched_only_once_its_plant_and_reference_are_there(rt_args):
    """What the launcher waits for after a respawn (supervisor._up): the line comes once the odometry
    and reference publishers and the command subscriber exist — each missing one keeps it back — even
    with use_sim_time and no /clock at all (the clock is held during a respawn). Its own namespace:
    on rclpy a node an earlier test left for the garbage collector still has its endpoints."""
    rt = rt_args("-r", "__ns:=/quad28", *_cfg("quadrotor.yaml", "controller.yaml", "fleet.yaml"),
                 "-p", "use_sim_time:=true")
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_msgs_py import msg as M
    from tsquad_msgs_py.nodekit import MATCHED_MARK
    ctl = ControllerNode()
    cap = capture(ctl)
    probe = rt.Node("probe")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(ctl)
    ex.add_node(probe)
    odom = probe.create_publisher(M.Odometry, "/quad28/odom", 10)
    ref = probe.create_publisher(M.MultiDOFJointTrajectory, "/quad28/reference", 10)
    assert spin_until(ex, lambda: odom.get_subscription_count() >= 1 and ref.get_subscription_count() >= 1)
    spin_until(ex, lambda: MATCHED_MARK in cap.text("info"), timeout=0.5)
    assert MATCHED_MARK not in cap.text("info")          # nobody takes its commands yet
    probe.create_subscription(M.WrenchStamped, "/quad28/cmd_wrench", lambda m: None, 10)
    assert spin_until(ex, lambda: MATCHED_MARK in cap.text("info"))
    line = next(m for m in cap.text("info").splitlines() if MATCHED_MARK in m)
    assert "/quad28/cmd_wrench" in line and "/quad28/odom" in line and "/quad28/reference" in line


@pytest.mark.standalone_only
def test_sim_time_nodes_take_clock_only_at_their_timers_steps(rt_args):
    """docs/runtime.md, "/clock kept at the ticks a node's timers need": the leader and formation
    nodes keep the 20 ms steps (their 50 Hz), the markers the 100 ms ones, a controller its
    watchdog's 50 ms unless odom_timeout_s is within 1.5 watchdog periods, the plant every step;
    the clock node stamps each step with the staircase the filters cut."""
    rt = rt_args(*_cfg("quadrotor.yaml", "controller.yaml", "fleet.yaml"), "-p", "scenario:=x", "-p", "index:=1",
                 "-p", "use_sim_time:=true")
    from tsquad_bringup.clock_node import ClockNode
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_formation.formation_node import FormationNode
    from tsquad_formation.leader_node import LeaderNode
    from tsquad_formation.markers_node import MarkersNode
    from tsquad_msgs_py.clock_stamps import source_stamp, weights
    ms = 1_000_000
    w = weights()
    kept = {"leader": (LeaderNode(namespace="/quad0"), w[20 * ms]),
            "formation": (FormationNode(namespace="/quad1"), w[20 * ms]),
            "markers": (MarkersNode(), w[100 * ms]),
            "controller": (ControllerNode(namespace="/quad1"), w[50 * ms]),
            "tight controller": (ControllerNode(namespace="/quad2", parameter_overrides=[
                rt.Parameter("odom_timeout_s", value=0.06)]), 0),
            "plant": (DynamicsNode(namespace="/quad1"), 0)}
    ex = rt.SingleThreadedExecutor()
    for n, _ in kept.values():
        ex.add_node(n)                  # which makes each /clock reader, once the node's timers exist
    assert {k: n._clock_sub.minimum_separation_ns for k, (n, _) in kept.items()} == \
        {k: want for k, (_, want) in kept.items()}
    clock = ClockNode(parameter_overrides=[rt.Parameter("use_sim_time", value=False)])
    sent = []
    clock._publish_at = lambda msg, stamp: sent.append((msg.clock.sec * 10**9 + msg.clock.nanosec, stamp))
    for k in range(12):
        clock.k = k
        clock.publish_step()
    assert sent == [(k * 10 * ms, source_stamp(clock._stamp_anchor, k * 10 * ms)) for k in range(12)]
