"""What a message costs a sleeping process: the wake-up, not the Python (issue 13, docs/runtime.md).

Three figures, CPU time per event (user + system of the process, all threads):

* ``sleep_wake_us``: a Python loop of ``time.sleep(0.01)`` (the cost of being woken at 100 Hz);
* ``one_topic_us``: one PoseStamped topic at 100 Hz into a subscriber process on the standalone
  runtime (loopback), per sample; the publisher's cost per sample beside it;
* ``four_topics_us``: four topics at 100 Hz whose samples are sent together, per sample;
* ``clock_50hz_timer_pct``: a sim-time node whose only work is a 50 Hz timer, on a 100 Hz
  ``/clock`` stamped as the clock node stamps it, CPU in % of a core: taking every tick
  (``every_tick``) and with ``nodekit.subsample_clock`` (``subsampled``: its reader keeps the
  timer's ticks only, tsquad_msgs_py.clock_stamps); two interleaved runs of each, and the share
  of the clock's steps each took (``clock_steps_taken``).
* ``floor_us``: what a sample costs its reader process below any node code, on bare
  cyclonedds-python (a small struct at 100 Hz, per sample): ``no_python`` (a reader no Python code
  reads: Cyclone's receive thread only), ``python_callback`` (a listener whose Python callback does
  nothing: the price of entering the interpreter once per sample), ``python_take`` (that callback
  takes the sample). The 3 % per-node target is 300 us per 10 ms step, all threads.

Usage: ``python bench/wakeup.py [--seconds S]`` (~80 s); JSON on the last line.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from results import emit, sleep_wake  # bench/ is on sys.path: this file is run as a script

from tsquad_msgs_py import LOOPBACK_CONFIG

os.environ.setdefault("CYCLONEDDS_URI", "file://" + LOOPBACK_CONFIG)
if "ROS_DOMAIN_ID" not in os.environ:       # a domain no concurrent tsquad run holds (lock file)
    from tsquad_msgs_py.domain import claim_into_environment
    claim_into_environment(201, 230)


def subscriber(topics: int, seconds: float) -> None:
    """Child: take ``topics`` topics until 200 samples arrived, then count CPU over ``seconds``."""
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import PoseStamped
    rt.init(args=[])
    node = rt.Node("wakeup_sub")
    count = [0]

    def on(_msg):
        count[0] += 1
    for k in range(topics):
        node.create_subscription(PoseStamped, f"/wakeup_{k}", on, 10)
    cpu, n, wall = _measure(rt, node, count, 200, seconds)
    print(json.dumps({"per_sample_us": cpu / max(n, 1) * 1e6, "rate_hz": n / wall}), flush=True)
    rt.shutdown()


def _measure(rt, node, count, warm: int, seconds: float) -> tuple[float, int, float]:
    """Spin ``node`` until ``count[0]`` reached ``warm``, then for ``seconds``: (CPU s, events, wall s)."""
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    print("READY", flush=True)
    while count[0] < warm:
        ex.spin_once(0.5)
    c0, w0, k0 = time.process_time(), time.monotonic(), count[0]
    while time.monotonic() - w0 < seconds:
        ex.spin_once(0.5)
    return time.process_time() - c0, count[0] - k0, time.monotonic() - w0


def _paced(child, send) -> None:
    """``send()`` every 10 ms until ``child`` exits."""
    nxt = time.monotonic()
    while child.poll() is None:
        send()
        nxt += 0.01
        d = nxt - time.monotonic()
        if d > 0:
            time.sleep(d)


def clock_reader(subsample: bool, seconds: float) -> None:
    """Child: a sim-time node with a no-op 50 Hz timer; its CPU over ``seconds`` after 100 ticks."""
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.nodekit import subsample_clock
    rt.init(args=["x", "--ros-args", "-p", "use_sim_time:=true"])
    node = rt.Node("wakeup_clock")
    ticks = [0]
    node.create_timer(0.02, lambda: ticks.__setitem__(0, ticks[0] + 1))
    if subsample:
        subsample_clock(node)
    cpu, n, wall = _measure(rt, node, ticks, 100, seconds)
    taken = node._clock_sub.taken           # /clock samples taken, the warm-up's included
    print(json.dumps({"cpu_pct": 100.0 * cpu / wall, "timer_hz": n / wall, "clock_taken": taken}), flush=True)
    rt.shutdown()


def clock_case(subsample: bool, seconds: float) -> tuple[float, float]:
    """A 100 Hz /clock (the clock node's source stamps) into :func:`clock_reader`: its CPU % and the
    share of the steps it took."""
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.clock_stamps import source_stamp
    from tsquad_msgs_py.msg import Clock, Time
    child = subprocess.Popen([sys.executable, __file__, "--clock-child", "1" if subsample else "0",
                              "--seconds", str(seconds)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().startswith("READY")
    pub = rt.Node("wakeup_clock_pub").create_publisher(Clock, "/clock", 10)
    anchor, k = time.time_ns(), [0]

    def tick():
        k[0] += 1
        t = k[0] * 10_000_000
        pub.publish_at(Clock(clock=Time(sec=t // 10**9, nanosec=t % 10**9)), source_stamp(anchor, t))
    _paced(child, tick)
    out = json.loads(child.stdout.read().strip().splitlines()[-1])
    assert abs(out["timer_hz"] - 50.0) < 5.0, out          # the timer fired at its rate either way
    return round(out["cpu_pct"], 2), round(out["clock_taken"] / k[0], 2)


FLOOR_MODES = ("no_python", "python_callback", "python_take")


def _floor_topic():
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import make_idl_struct, types
    from cyclonedds.topic import Topic
    Counter = make_idl_struct("Counter", "wakeup::Counter", {"i": types.int64, "x": types.float64})
    qos = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(1))
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    return dp, Topic(dp, "wakeup_floor", Counter, qos=qos), Counter, qos


def floor_reader(mode: str, seconds: float) -> None:
    """Child: a bare cyclonedds-python reader of :func:`_floor_topic` in ``mode``; its CPU per
    sample over ``seconds`` (the samples sent in that window, from their counters)."""
    from cyclonedds.core import Listener
    from cyclonedds.sub import DataReader
    dp, topic, _cls, qos = _floor_topic()
    got = []
    listener = None
    if mode == "python_callback":
        listener = Listener(on_data_available=lambda _r: None)
    elif mode == "python_take":
        listener = Listener(on_data_available=lambda r: got.extend(r.take(10)))
    reader = DataReader(dp, topic, qos=qos, listener=listener)
    print("READY", flush=True)

    def last() -> int:              # the newest counter: taken (no_python) or seen by the callback
        while True:
            if mode == "python_take":
                if got:
                    return got[-1].i
            else:
                s = reader.read(1)
                if s:
                    return s[-1].i
            time.sleep(0.01)
    time.sleep(1.0)
    i0, c0, w0 = last(), time.process_time(), time.monotonic()
    time.sleep(seconds)
    c1, i1 = time.process_time(), last()
    print(json.dumps({"per_sample_us": (c1 - c0) / max(i1 - i0, 1) * 1e6,
                      "rate_hz": (i1 - i0) / (time.monotonic() - w0)}), flush=True)


def floor_case(mode: str, seconds: float) -> float:
    """:func:`floor_reader` in ``mode`` under a 100 Hz publisher: its CPU per sample, us."""
    from cyclonedds.pub import DataWriter
    child = subprocess.Popen([sys.executable, __file__, "--floor-child", mode, "--seconds", str(seconds)],
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().startswith("READY")
    dp, topic, cls, qos = _floor_topic()
    writer, k = DataWriter(dp, topic, qos=qos), [0]

    def send():
        k[0] += 1
        writer.write(cls(i=k[0], x=1.0))
    _paced(child, send)
    out = json.loads(child.stdout.read().strip().splitlines()[-1])
    assert out["rate_hz"] > 50.0, out
    return round(out["per_sample_us"], 1)


def publish(topics: int, seconds: float) -> dict:
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import PoseStamped
    child = subprocess.Popen([sys.executable, __file__, "--child", str(topics), "--seconds", str(seconds)],
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().startswith("READY")
    node = rt.Node("wakeup_pub")
    pubs = [node.create_publisher(PoseStamped, f"/wakeup_{k}", 10) for k in range(topics)]
    msg = PoseStamped()
    c0, sent = time.process_time(), [0]

    def send():
        for p in pubs:
            p.publish(msg)
        sent[0] += len(pubs)
    _paced(child, send)
    out = json.loads(child.stdout.read().strip().splitlines()[-1])
    out["publisher_per_sample_us"] = (time.process_time() - c0) / max(sent[0], 1) * 1e6
    return {k: round(v, 1) for k, v in out.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--child", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--clock-child", type=int, default=-1, help=argparse.SUPPRESS)
    ap.add_argument("--floor-child", choices=FLOOR_MODES, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.floor_child:
        floor_reader(a.floor_child, a.seconds)
        return 0
    if a.child:
        subscriber(a.child, a.seconds)
        return 0
    if a.clock_child >= 0:
        clock_reader(bool(a.clock_child), a.seconds)
        return 0
    from tsquad_msgs_py import runtime as rt
    rt.init(args=[])
    res = {"sleep_wake_us": round(sleep_wake(a.seconds), 1), "one_topic_us": publish(1, a.seconds),
           "four_topics_us": publish(4, a.seconds)}
    runs = [(sub, *clock_case(sub, a.seconds)) for sub in (False, True, False, True)]
    res["clock_50hz_timer_pct"] = {"every_tick": [c for s, c, _ in runs if not s],
                                   "subsampled": [c for s, c, _ in runs if s]}
    res["clock_steps_taken"] = {"every_tick": [f for s, _, f in runs if not s],
                                "subsampled": [f for s, _, f in runs if s]}
    floor = [(m, floor_case(m, a.seconds)) for m in FLOOR_MODES * 2]  # interleaved, twice each
    res["floor_us"] = {m: [v for k, v in floor if k == m] for m in FLOOR_MODES}
    res.update({"cores": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]})
    rt.shutdown()
    emit("wakeup", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
