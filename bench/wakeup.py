"""What a message costs a sleeping process: the wake-up, not the Python (issue 13, docs/runtime.md).

Three figures, CPU time per event (user + system of the process, all threads):

* ``sleep_wake_us``: a Python loop of ``time.sleep(0.01)`` (the cost of being woken at 100 Hz);
* ``one_topic_us``: one PoseStamped topic at 100 Hz into a subscriber process on the standalone
  runtime (loopback), per sample; the publisher's cost per sample beside it;
* ``four_topics_us``: four topics at 100 Hz whose samples are sent together, per sample.

Usage: ``python bench/wakeup.py [--seconds S]`` (~25 s); JSON on the last line.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from tsquad_msgs_py import LOOPBACK_CONFIG

os.environ.setdefault("CYCLONEDDS_URI", "file://" + LOOPBACK_CONFIG)
if "ROS_DOMAIN_ID" not in os.environ:       # a domain no concurrent tsquad run holds (lock file)
    from tsquad_msgs_py.domain import claim_into_environment
    claim_into_environment(201, 230)


def sleep_wake(seconds: float) -> float:
    c0, w0, n = time.process_time(), time.monotonic(), 0
    while time.monotonic() - w0 < seconds:
        time.sleep(0.01)
        n += 1
    return (time.process_time() - c0) / n * 1e6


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
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    print("READY", flush=True)
    while count[0] < 200:
        ex.spin_once(0.5)
    c0, w0, k0 = time.process_time(), time.monotonic(), count[0]
    while time.monotonic() - w0 < seconds:
        ex.spin_once(0.5)
    print(json.dumps({"per_sample_us": (time.process_time() - c0) / max(count[0] - k0, 1) * 1e6,
                      "rate_hz": (count[0] - k0) / (time.monotonic() - w0)}), flush=True)
    rt.shutdown()


def publish(topics: int, seconds: float) -> dict:
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import PoseStamped
    child = subprocess.Popen([sys.executable, __file__, "--child", str(topics), "--seconds", str(seconds)],
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().startswith("READY")
    node = rt.Node("wakeup_pub")
    pubs = [node.create_publisher(PoseStamped, f"/wakeup_{k}", 10) for k in range(topics)]
    msg = PoseStamped()
    c0, sent, nxt = time.process_time(), 0, time.monotonic()
    while child.poll() is None:
        for p in pubs:
            p.publish(msg)
            sent += 1
        nxt += 0.01
        d = nxt - time.monotonic()
        if d > 0:
            time.sleep(d)
    out = json.loads(child.stdout.read().strip().splitlines()[-1])
    out["publisher_per_sample_us"] = (time.process_time() - c0) / max(sent, 1) * 1e6
    return {k: round(v, 1) for k, v in out.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--child", type=int, default=0, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        subscriber(a.child, a.seconds)
        return 0
    from tsquad_msgs_py import runtime as rt
    rt.init(args=[])
    res = {"sleep_wake_us": round(sleep_wake(a.seconds), 1), "one_topic_us": publish(1, a.seconds),
           "four_topics_us": publish(4, a.seconds), "cores": os.cpu_count(),
           "load_avg_1min": os.getloadavg()[0]}
    rt.shutdown()
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
