"""End to end (issue 12): real node processes fed malformed raw samples on their input topic,
interleaved with valid input, from this process. Each node must stay alive, keep answering
the valid input at its rate, report the drops (rate-limited warning naming our writer's GUID,
and the one-line summary at shutdown) and exit 0 on SIGINT.

The raw samples go through ``Publisher.publish(bytes)``. Cyclone DDS (cyclonedds-python)
parses every sample on write and on receive and refuses structurally broken ones, so what
reaches a node from a Cyclone peer is the "parses but is wrong" part of the corpus: strings
that are not UTF-8, junk after the message, unknown encapsulation ids. Those are sent; the
refused ones are counted, and the decoder fuzz suite covers them without DDS.
"""
import math
import os
import re
import signal
import time

import fuzz_corpus as fc
import pytest

from tsquad_msgs_py.codec import DecodeError
from tsquad_msgs_py.idl import message_class

pytestmark = pytest.mark.skipif(os.environ.get("TSQUAD_RUNTIME") != "standalone",
                                reason="raw serialized publishing is the standalone runtime's")

RATE_HZ = 100.0
JUNK_PER_TICK = 3          # < the nodes' reader depth (5; dynamics' cmd_wrench: 1, see below)
# the valid sample goes last in its tick so junk never displaces it from a keep-last history
KNOWN_ENCAPSULATIONS = (0x0002, 0x0003, 0x0006, 0x0007, 0x0008, 0x0009, 0x000A, 0x000B)


def malformed_corpus(type_name, frame="map", child="quad1/base_link", limit=1200):
    """Samples of type_name the decoder rejects, built from valid ones (deterministic)."""
    cls = message_class(type_name)
    base = []
    for m in fc.valid_samples(type_name):
        if hasattr(m, "header") and m.header.frame_id == "map":
            m.header.frame_id = frame
        if hasattr(m, "child_frame_id") and m.child_frame_id:
            m.child_frame_id = child
        base += fc.encodings(m)
    out = []
    for d in base:
        out += [bad for _, bad in fc.bad_utf8(type_name, d)]
        out += [d + b"\x01" * k for k in (4, 5, 9, 64)]
        # only the ids Cyclone knows: with an unknown one (e.g. 0x0005) the receiving Cyclone
        # drops the whole RTPS packet as malformed (valid samples batched with it included),
        # so it never reaches a decoder - see docs/wire_input.md
        out += [bad for enc, bad in fc.other_encapsulations(d) if enc in KNOWN_ENCAPSULATIONS]
        out += [bad for _, bad in fc.truncations(d)][::7]
        out += [bad for _, _, bad, _ in fc.bad_lengths(type_name, d)]
    keep = []
    for b in out:
        try:
            cls.deserialize(b)
        except DecodeError:
            keep.append(b)
    return keep[:limit]


def guid_text(writer):
    b = writer.guid.bytes
    return ".".join(b[i:i + 4].hex() for i in range(0, 16, 4))


def start_node(tmp_path, name, ns, module, files, params=None, runtime="standalone"):
    from tsquad_bringup.graph.fleet import NodeSpec
    from tsquad_bringup.graph.processes import Child, child_env
    from tsquad_msgs_py.params_file import config_dir
    cfg = config_dir()
    spec = NodeSpec(name, ns, module, [cfg / f for f in files], params=params or {}, sim_time=False)
    env = child_env(runtime)
    return Child(spec, env, tmp_path)


def spin_until(ex, cond, timeout):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        ex.spin_once(0.02)
    return cond()


def fuzz_node(rt, node, child, junk_pub, send_valid, answers, corpus, junk_per_tick=JUNK_PER_TICK,
              valid_every=1):
    """Drive the node at RATE_HZ: each tick the next junk samples then one valid input, or
    (valid_every=2) valid input and junk on alternate ticks.

    Returns (sent_ok, refused, valid_sent, seconds, answers_in_phase, answers_before_phase)."""
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    # warm-up: the node answers valid input before any junk is sent
    warm = node.create_timer(1.0 / RATE_HZ, send_valid)
    assert spin_until(ex, lambda: answers() >= 20, timeout=90), child.tail()
    node.destroy_timer(warm)
    state = {"i": 0, "sent": 0, "refused": 0, "ticks": 0, "valid": 0}

    def tick():
        valid_tick = state["ticks"] % valid_every == 0
        state["ticks"] += 1
        if valid_tick and valid_every > 1:       # valid and junk take turns
            send_valid()
            state["valid"] += 1
            return
        for _ in range(junk_per_tick):
            if state["i"] >= len(corpus):
                break
            item = corpus[state["i"]]
            pub, raw = item if isinstance(item, tuple) else (junk_pub, item)
            try:
                pub.publish(raw)
                state["sent"] += 1
            except ValueError:            # refused by Cyclone's own parser at the writer
                state["refused"] += 1
            state["i"] += 1
        if valid_every == 1:                       # junk first, the valid sample last
            send_valid()
            state["valid"] += 1
    n0, t0 = answers(), time.monotonic()
    node.create_timer(1.0 / RATE_HZ, tick)
    assert spin_until(ex, lambda: state["i"] >= len(corpus) and state["ticks"] >= 300, timeout=120)
    assert child.poll() is None, child.tail()
    secs = time.monotonic() - t0
    got = answers() - n0
    ex.shutdown()
    return state["sent"], state["refused"], state["valid"], secs, got, n0


def stop_and_read_log(child):
    t0 = time.monotonic()
    child.signal(signal.SIGINT)
    code = child.proc.wait(timeout=20)
    took = time.monotonic() - t0
    child.close()
    return code, took, child.log_path.read_text(errors="replace")


def check_reported(log, topic, writer_guid, sent):
    m = re.search(r"input diagnostics: dropped malformed samples: .*?" + re.escape(topic) + r": (\d+) \(last: ", log)
    assert m, log[-3000:]
    dropped = int(m.group(1))
    # the reader history (keep-last) may overwrite a few junk samples before the node takes them
    assert 0 < dropped <= sent, (dropped, sent)
    assert f"dropped malformed sample on {topic} from writer {writer_guid}" in log, log[-3000:]
    assert "Traceback" not in log, log[-3000:]
    # the raw writer pads like Cyclone does: no RTPS packet of ours is dropped as malformed
    assert "malformed packet" not in log, log[-3000:]
    return dropped


def fuzz_controller(tmp_path, rt, runtime):
    """controller_node on ``runtime`` fed valid odometry at RATE_HZ with the odometry corpus between:
    it must hold the control rate, answer the valid odometry and exit 0 on SIGINT. Returns
    (junk sent, refused by Cyclone, command rate, valid answered, valid sent, SIGINT->exit s, log, writer GUID)."""
    import numpy as np

    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import Odometry, WrenchStamped
    child = start_node(tmp_path, "controller", "/quad1", "tsquad_controller.controller_node",
                       ["quadrotor.yaml", "controller.yaml", "fleet.yaml", "nodes/controller.yaml"], runtime=runtime)
    try:
        node = rt.Node("fuzz_driver")
        odom = node.create_publisher(Odometry, "/quad1/odom", 10)
        stamps_sent, answered = set(), []
        node.create_subscription(WrenchStamped, "/quad1/cmd_wrench",
                                 lambda m: answered.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), 100)
        x = np.zeros(12)
        x[[6, 8, 10]] = [0.0, 0.0, 1.0]

        def send_valid():
            now = node.get_clock().now().nanoseconds
            stamps_sent.add(now)
            odom.publish(convert.state_to_odometry(x, now, "map", "quad1/base_link"))
        corpus = malformed_corpus("nav_msgs/msg/Odometry")
        assert len(corpus) > 300
        sent, refused, ticks, secs, got, before = fuzz_node(rt, node, child, odom, send_valid,
                                                            lambda: len(answered), corpus)
        assert sent > 100, (sent, refused)            # parseable-but-wrong samples did reach the node
        rate = got / secs
        answered_valid = sum(1 for s in answered[before:] if s in stamps_sent)
        assert rate > 0.8 * RATE_HZ, (rate, got, secs)             # control rate held under junk
        assert answered_valid >= 0.9 * ticks, (answered_valid, ticks)   # valid odometry answered
        code, took, log = stop_and_read_log(child)
        assert code == 0, log[-3000:]
        assert "Traceback" not in log, log[-3000:]
        return sent, refused, rate, answered_valid, ticks, took, log, guid_text(odom._writer)
    finally:
        if child.poll() is None:
            child.signal(signal.SIGKILL)
            child.proc.wait()


@pytest.mark.timeout(300)
def test_controller_node_survives_malformed_odometry(tmp_path, rt):
    sent, refused, rate, valid, ticks, took, log, writer = fuzz_controller(tmp_path, rt, "standalone")
    dropped = check_reported(log, "/quad1/odom", writer, sent)
    print(f"\ncontroller: junk sent {sent} (refused by Cyclone {refused}), dropped+counted {dropped}, "
          f"commands {rate:.1f}/s, valid odometry answered {valid}/{ticks}, SIGINT->exit {took:.2f} s")


@pytest.mark.timeout(300)
def test_dynamics_node_survives_malformed_commands(tmp_path, rt):
    """dynamics takes cmd_wrench with depth 1 (latest command wins): junk can displace a valid
    command, which only holds the previous one; odometry must keep flowing at its rate."""
    from tsquad_dynamics.params import load_quad_params
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import Odometry, WrenchStamped
    p = load_quad_params()
    child = start_node(tmp_path, "dynamics", "/quad2", "tsquad_dynamics.dynamics_node",
                       ["quadrotor.yaml", "fleet.yaml", "nodes/dynamics.yaml"], {"initial_position": [0.0, 0.0, 1.0]})
    try:
        node = rt.Node("fuzz_driver")
        cmd = node.create_publisher(WrenchStamped, "/quad2/cmd_wrench", 10)
        odoms = []
        node.create_subscription(Odometry, "/quad2/odom", lambda m: odoms.append(m.pose.pose.position.z), 100)

        def send_valid():
            now = node.get_clock().now().nanoseconds
            cmd.publish(convert.command_to_wrench([p.m * p.g, 0, 0, 0], p.l, now, "quad2/base_link"))
        corpus = malformed_corpus("geometry_msgs/msg/WrenchStamped")
        # depth 1: a junk sample written right after a valid command would displace it (and the
        # reverse), so they take turns, one per tick
        sent, refused, ticks, secs, got, _ = fuzz_node(rt, node, child, cmd, send_valid, lambda: len(odoms),
                                                      corpus, junk_per_tick=1, valid_every=2)
        assert sent > 50
        assert got / secs > 0.8 * RATE_HZ, (got, secs)
        assert all(math.isfinite(z) for z in odoms)
        code, took, log = stop_and_read_log(child)
        assert code == 0, log[-3000:]
        dropped = check_reported(log, "/quad2/cmd_wrench", guid_text(cmd._writer), sent)
        assert "first command received" in log
        print(f"\ndynamics: junk sent {sent} (refused {refused}), dropped+counted {dropped}, "
              f"odometry {got / secs:.1f}/s, SIGINT->exit {took:.2f} s")
    finally:
        if child.poll() is None:
            child.signal(signal.SIGKILL)
            child.proc.wait()


@pytest.mark.timeout(300)
def test_formation_node_survives_malformed_leader_odometry_and_pose(tmp_path, rt):
    """formation_node (follower 1): junk on the leader's odom and on its own pose, valid
    leader odometry and own pose at 100 Hz: it keeps publishing references at its 50 Hz."""
    import numpy as np

    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, PoseStamped
    child = start_node(tmp_path, "formation", "/quad1", "tsquad_formation.formation_node",
                       ["fleet.yaml", "nodes/formation.yaml"], {"scenario": "x", "index": 1})
    try:
        node = rt.Node("fuzz_driver")
        lodom = node.create_publisher(Odometry, "/quad0/odom", 10)
        pose = node.create_publisher(PoseStamped, "/quad1/pose", 10)
        refs = []
        node.create_subscription(MultiDOFJointTrajectory, "/quad1/reference", lambda m: refs.append(1), 100)
        xl, xo = np.zeros(12), np.zeros(12)
        xl[10], xo[[6, 10]] = 2.0, [1.0, 2.0]

        def send_valid():
            now = node.get_clock().now().nanoseconds
            lodom.publish(convert.state_to_odometry(xl, now, "map", "quad0/base_link"))
            pose.publish(convert.state_to_pose_stamped(xo, now, "map"))
        a = malformed_corpus("nav_msgs/msg/Odometry", child="quad0/base_link", limit=600)
        b = malformed_corpus("geometry_msgs/msg/PoseStamped", limit=600)
        corpus = [x for pair in zip([(lodom, d) for d in a], [(pose, d) for d in b]) for x in pair]
        sent, refused, ticks, secs, got, _ = fuzz_node(rt, node, child, None, send_valid, lambda: len(refs),
                                                      corpus, junk_per_tick=2)
        assert sent > 100
        assert got / secs > 0.8 * 50.0, (got, secs)          # its own 50 Hz reference rate
        code, took, log = stop_and_read_log(child)
        assert code == 0, log[-3000:]
        d0 = check_reported(log, "/quad0/odom", guid_text(lodom._writer), sent)
        d1 = check_reported(log, "/quad1/pose", guid_text(pose._writer), sent)
        print(f"\nformation: junk sent {sent} (refused {refused}), dropped+counted {d0} + {d1}, "
              f"references {got / secs:.1f}/s, SIGINT->exit {took:.2f} s")
    finally:
        if child.poll() is None:
            child.signal(signal.SIGKILL)
            child.proc.wait()


@pytest.mark.skipif(os.environ.get("TSQUAD_FUZZ_RCLPY_NODES") != "1",
                    reason="needs ROS 2 sourced for the node process (set TSQUAD_FUZZ_RCLPY_NODES=1; "
                           ".ci/ros2_stage.sh does where ../shared/ros2-jazzy exists)")
@pytest.mark.timeout(300)
def test_rclpy_controller_node_survives_the_corpus(tmp_path, rt):
    """The same corpus against controller_node on rclpy (rmw_cyclonedds_cpp decodes there): it
    keeps commanding at the control rate, answers the valid odometry and exits cleanly."""
    sent, _, rate, valid, ticks, took, _, _ = fuzz_controller(tmp_path, rt, "rclpy")
    print(f"\nrclpy controller: junk sent {sent}, commands {rate:.1f}/s, "
          f"valid odometry answered {valid}/{ticks}, SIGINT->exit {took:.2f} s")
