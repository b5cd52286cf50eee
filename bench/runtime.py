"""Benchmark of the standalone runtime between two processes (loopback DDS only).

* one-way latency of nav_msgs/Odometry published by a timer at 100 Hz and 1 kHz
  (stamp = CLOCK_REALTIME at publish, compared at the subscriber callback);
* the largest Odometry rate one subscriber process sustains without loss
  (reliable; reader keep-last 1000; stepped up until a sequence gap appears).

* ``decode_us``: in-process decode cost of one valid sample (Odometry, and a
  10-point MultiDOFJointTrajectory), CPU time, best of 5 runs of 20,000 decodes: the
  codec's hot path, measured without DDS (and in process CPU time, so other load on a
  shared machine disturbs it little) so it is stable enough to compare versions.

Last line of output: ``{"latency_ms": {"p50": ..., "p99": ...}, "max_rate_hz": ..., "decode_us": {...}}``
(latency of the 1 kHz run; per-rate details on the lines above), also appended to
bench/results/runtime.jsonl (bench/results.py), as is the ``--stages`` object.

``--stages`` instead measures what one odometry message costs a ``controller_node`` stage by
stage (issue 13), in process CPU time (best of 3 runs of 20,000; a busy machine disturbs it
little): take + decode, conversion, input checks, the control law (compiled and numpy), the
command, its publication, an idle executor wake-up, and a whole write -> spin_once -> on_odom
round through a reader of the node's own participant. JSON on the last line (``stages_us``).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "src", "tsquad_msgs_py"))
from results import emit  # noqa: E402  (bench/ is on sys.path: this file is run as a script)

from tsquad_msgs_py import LOOPBACK_CONFIG  # noqa: E402

os.environ["CYCLONEDDS_URI"] = "file://" + LOOPBACK_CONFIG      # never off loopback
if "ROS_DOMAIN_ID" not in os.environ:       # a domain no concurrent tsquad run holds (lock file)
    from tsquad_msgs_py.domain import claim_into_environment
    claim_into_environment(201, 230)
os.environ["TSQUAD_RUNTIME"] = "standalone"


def publisher(mode: str, rate: float, seconds: float):
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import Odometry
    rt.init([])
    node = rt.Node("bench_pub")
    pub = node.create_publisher(Odometry, "/bench/odom", 10)
    pub.wait_for_subscribers(1, 10.0)
    time.sleep(0.3)  # let the reader side finish discovering this writer too
    msg = Odometry()
    msg.header.frame_id = "odom"
    seq = [0]
    if mode == "timer":
        def tick():
            ns = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            msg.pose.pose.position.x = float(seq[0])
            seq[0] += 1
            pub.publish(msg)
        node.create_timer(1.0 / rate, tick)
        ex = rt.SingleThreadedExecutor()
        ex.add_node(node)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(0.05)
    else:  # paced flood: publish in 1 ms batches at `rate`
        start = time.monotonic()
        n_total = int(rate * seconds)
        while seq[0] < n_total:
            due = int((time.monotonic() - start) * rate) + 1
            while seq[0] < min(due, n_total):
                msg.pose.pose.position.x = float(seq[0])
                seq[0] += 1
                pub.publish(msg)
            time.sleep(0.0005)
    msg.child_frame_id = "END"
    for _ in range(20):
        pub.publish(msg)
        time.sleep(0.01)
    rt.shutdown()


def run(mode: str, rate: float, seconds: float):
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import Odometry
    node = rt.Node("bench_sub_%d" % int(rate))
    lat, seqs, done = [], [], [False]

    def cb(m):
        if m.child_frame_id == "END":
            done[0] = True
            return
        lat.append(time.time_ns() - (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec))
        seqs.append(int(m.pose.pose.position.x))
    # the flood run uses a deeper reader history so short scheduling hiccups are absorbed;
    # "sustained" = no sequence gap over the whole run
    node.create_subscription(Odometry, "/bench/odom", cb, 10 if mode == "timer" else 1000)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    child = subprocess.Popen([sys.executable, __file__, "--child", mode, str(rate), str(seconds)])
    deadline = time.monotonic() + seconds + 20
    while not done[0] and time.monotonic() < deadline:
        ex.spin_once(0.1)
    child.wait()
    node.destroy_node()
    # gaps between the first and the last sample received (start-up before the reader has
    # discovered the writer is not counted), plus any missing tail
    expected_last = seq_total(mode, rate, seconds) - 1
    lost = (expected_last - min(seqs) + 1 - len(set(seqs))) if seqs else int(rate * seconds)
    if mode == "timer":
        lost = (max(seqs) - min(seqs) + 1 - len(set(seqs))) if seqs else -1
    return lat, len(seqs), lost


def seq_total(mode, rate, seconds):
    return int(rate * seconds)


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q / 100.0 * len(v)))] / 1e6 if v else float("nan")


def decode_us(n: int = 20000, repeats: int = 5) -> dict:
    """Microseconds per deserialize() of a typical valid sample (best of `repeats`)."""
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint, Odometry, Transform, Twist
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = "map", "quad1/base_link"
    odom.pose.pose.position.x = 1.5
    traj = MultiDOFJointTrajectory()
    traj.header.frame_id, traj.joint_names = "map", ["quad1"]
    traj.points = [MultiDOFJointTrajectoryPoint(transforms=[Transform()], velocities=[Twist()],
                                                accelerations=[Twist()]) for _ in range(10)]
    out = {}
    for name, msg in (("Odometry", odom), ("MultiDOFJointTrajectory", traj)):
        data, de = msg.serialize(), type(msg).deserialize
        best = float("inf")
        for _ in range(repeats):
            t0 = time.process_time()
            for _ in range(n):
                de(data)
            best = min(best, time.process_time() - t0)
        out[name] = round(best / n * 1e6, 3)
    return out


def _controller_under_test():
    """A controller_node (namespace /bench) in this process with its compiled law loaded, an
    odometry sample (message, bytes, state) and a publisher and executor on its participant."""
    import types

    import numpy as np

    from tsquad_msgs_py import convert
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.params_file import config_dir
    c = config_dir()
    files = [a for f in ("quadrotor.yaml", "controller.yaml", "fleet.yaml", "nodes/controller.yaml")
             for a in ("--params-file", str(c / f))]
    rt.init(["bench", "--ros-args", *files])
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_msgs_py.msg import Odometry
    node = ControllerNode(namespace="/bench")
    # the node loads the compiled law on a thread: wait for it (calling compile_step again while
    # that thread loads returns at once, and the numpy law was measured as "compiled")
    getattr(node.logic.ctrl, "wait_compiled", lambda _t: None)(60.0)
    node.odom_gate.max_age_ns = 0                     # the stamps below are not on the node's clock
    x = np.zeros(12)
    x[[6, 8, 10]] = (1.0, 2.0, 3.0)
    msg = convert.state_to_odometry(x, time.time_ns(), "map", "bench/base_link")
    node.logic.refs.put(0, np.zeros(12))
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    return types.SimpleNamespace(node=node, msg=msg, data=msg.serialize(), state=convert.odometry_to_state(msg),
                                 pub=node.create_publisher(Odometry, "odom", 10), ex=ex,
                                 sub=next(s_ for s_ in node.subscriptions if s_.topic_name == "/bench/odom"))


def _best_us(fn, k: int) -> float:
    """µs of process CPU time per call of ``fn``, best of 3 runs of ``k`` calls."""
    out = float("inf")
    for _ in range(3):
        t0 = time.process_time()
        for _ in range(k):
            fn()
        out = min(out, time.process_time() - t0)
    return round(out / k * 1e6, 2)


def stages_us(n: int = 20000) -> dict:
    """Per-stage cost of one odometry message in a controller_node (module doc), µs."""
    import numpy as np

    from tsquad_msgs_py import convert
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.codec import stamped_reader
    from tsquad_msgs_py.msg import Odometry
    from tsquad_msgs_py.nodekit import finite_or_none
    b = _controller_under_test()
    node, msg, data, state, pub, ex = b.node, b.msg, b.data, b.state, b.pub, b.ex
    u = np.array([9.0, 0.1, 0.1, 0.1])

    def best(fn, k=n):
        return _best_us(fn, k)

    def write_take():
        pub._writer.write(msg)
        b.sub.take()

    def write_spin():
        pub._writer.write(msg)
        ex.spin_once(0)
    ctrl = node.logic.ctrl
    read = stamped_reader("nav_msgs/msg/Odometry")
    got = read(data)
    res = {"decode": best(lambda: Odometry.deserialize(data)),
           "read (stamped_reader)": best(lambda: read(data)),
           "odometry_to_state": best(lambda: convert.odometry_to_state(msg)),
           "odometry_values_to_state": best(lambda: convert.odometry_values_to_state(got[2])),
           "finite_or_none(odometry_values_to_state)": best(lambda: finite_or_none(convert.odometry_values_to_state,
                                                                                   got[2])),
           "gate_check": best(lambda: node.odom_gate.check_stamped("/bench/odom", "map", got[0], state, 0)),
           "control_law_compiled": best(lambda: node.logic.command(state, 5)),
           "control_law_numpy": best(lambda: ctrl.control(state[None, :], np.zeros((1, 12)))[0], 2000),
           "command_to_wrench": best(lambda: convert.command_to_wrench(u, 0.2, 10**9, "b", msg=node._cmd)),
           "publish": best(lambda: node.cmd_pub.publish(node._cmd), 5000),
           "on_odom (read included)": best(lambda: node.on_odom(read(data)), 5000),
           "write": best(lambda: pub._writer.write(msg), 5000),
           "write+take+read": best(write_take, 5000),
           "spin_once_idle": best(lambda: ex.spin_once(0), 5000),
           "write+spin_once+on_odom": best(write_spin, 3000)}
    ex.shutdown()
    node.destroy_node()
    rt.shutdown()
    return res


def main():
    from tsquad_msgs_py import runtime as rt
    dec = decode_us()
    print(f"decode: {dec} us/sample", flush=True)
    rt.init([])
    results = {}
    for rate, secs in ((100.0, 3.0), (1000.0, 5.0)):
        lat, n, lost = run("timer", rate, secs)
        lat = lat[int(rate * 0.2):]   # drop warm-up
        results[rate] = (pct(lat, 50), pct(lat, 99))
        print(f"latency @ {rate:.0f} Hz: n={n} lost={lost} p50={results[rate][0]:.3f} ms "
              f"p99={results[rate][1]:.3f} ms max={max(lat) / 1e6:.3f} ms", flush=True)
    best = 0
    for rate in (5000, 10000, 20000, 30000, 40000, 50000, 60000, 80000):
        _, n, lost = run("flood", float(rate), 2.0)
        print(f"rate {rate} msg/s: received {n}, lost {lost}", flush=True)
        if lost:
            break
        best = rate
    rt.shutdown()
    emit("runtime", {"latency_ms": {"p50": round(results[1000.0][0], 4), "p99": round(results[1000.0][1], 4)},
                      "latency_100hz_ms": {"p50": round(results[100.0][0], 4), "p99": round(results[100.0][1], 4)},
                      "max_rate_hz": best, "decode_us": dec})


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        publisher(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))
    elif "--stages" in sys.argv:
        st = stages_us()
        for k, v in st.items():
            print(f"{k:36s} {v:8.2f} us", flush=True)
        emit("runtime", {"stages_us": st})
    else:
        main()
