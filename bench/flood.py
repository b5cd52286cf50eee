"""Flood measurement (issue 12): malformed samples at 20,000/s on a vehicle's ``odom`` while real
odometry flows at 100 Hz, against a real standalone ``controller_node`` process (loopback DDS only).

Phases: (1) baseline, real odometry only, ~3 s; (2) flood, ~10 s: a second process writes junk
that parses for Cyclone DDS but not for the decoder (strings that are not UTF-8, junk after the
message: the kinds that reach a node through a Cyclone reader) on the same topic; (3) SIGINT to
the node while the flood is still on, timed until the process has exited.

Measured: node alive after the flood, control rate (cmd_wrench/s, the controller answers each
accepted odometry), fraction of real odometry answered (command stamp == odometry stamp), CPU of
the node process (% of one core, from /proc), junk rate achieved, drops the node reported in its
shutdown summary, SIGINT-to-exit time (target < 1 s) and SIGINT-to-destroy_node (the node's
own reaction; the rest is interpreter and library teardown).

    python bench/flood.py [--seconds 10] [--rate 20000]

Last line of output: one JSON object with those figures, also appended to bench/results/flood.jsonl.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "src", "tsquad_msgs_py"))
from results import emit  # noqa: E402  (bench/ is on sys.path: this file is run as a script)

from tsquad_msgs_py import LOOPBACK_CONFIG  # noqa: E402

os.environ["CYCLONEDDS_URI"] = "file://" + LOOPBACK_CONFIG      # never off loopback
if "ROS_DOMAIN_ID" not in os.environ:       # a domain no concurrent tsquad run holds (lock file)
    from tsquad_msgs_py.domain import claim_into_environment
    claim_into_environment(201, 230)
os.environ["TSQUAD_RUNTIME"] = "standalone"

NS = "/quad1"
ODOM_HZ = 100.0


def junk_samples() -> list:
    """Odometry samples the decoder must reject but Cyclone DDS accepts (so they reach the node)."""
    from tsquad_msgs_py.codec import DecodeError
    from tsquad_msgs_py.msg import Odometry
    m = Odometry()
    m.header.frame_id, m.child_frame_id = "map", "quad1/base_link"
    m.header.stamp.sec = int(time.time())
    d = m.serialize()
    out = []
    for at in range(16, 19):                       # header.frame_id "map"
        for bad in (b"\x80", b"\xff", b"\xc3"):
            out.append(d[:at] + bad + d[at + 1:])
    for at in range(24, 24 + 14):                  # child_frame_id
        out.append(d[:at] + b"\xfe" + d[at + 1:])
    for k in (4, 8, 64):                           # junk after a complete message (the costliest: full decode)
        out.append(d + b"\x01" * k)
    for b in out:
        try:
            Odometry.deserialize(b)
            raise AssertionError("junk sample decoded")
        except DecodeError:
            pass
    return out


def junk_child(seconds: float, rate: float) -> None:
    """Publish junk at `rate` for `seconds` in 1 ms batches; report what was written."""
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import Odometry
    rt.init([])
    node = rt.Node("flood_junk")
    pub = node.create_publisher(Odometry, f"{NS}/odom", 10)
    if not pub.wait_for_subscribers(1, 30.0):
        print("NOMATCH", flush=True)
        return
    samples = junk_samples()
    print("FLOODING", flush=True)
    start = time.monotonic()
    n = refused = 0
    total = int(rate * seconds)
    while n < total:
        due = min(total, int((time.monotonic() - start) * rate) + 1)
        while n < due:
            try:
                pub.publish(samples[n % len(samples)])
            except ValueError:
                refused += 1
            n += 1
        time.sleep(0.0005)
    took = time.monotonic() - start
    print(json.dumps({"junk_written": n - refused, "junk_refused": refused, "junk_seconds": round(took, 3)}),
          flush=True)
    rt.shutdown()


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class _Driver:
    """The bench's own node: real odometry at ``ODOM_HZ`` on the vehicle's topic, the controller's
    commands collected; measures a window of the run."""

    def __init__(self):
        import numpy as np

        from tsquad_msgs_py import convert
        from tsquad_msgs_py import runtime as rt
        from tsquad_msgs_py.msg import Odometry, WrenchStamped
        self.node = node = rt.Node("flood_driver")
        odom = node.create_publisher(Odometry, f"{NS}/odom", 10)
        self.answered, self.sent = [], []
        node.create_subscription(WrenchStamped, f"{NS}/cmd_wrench",
                                 lambda m: self.answered.append(m.header.stamp.sec * 1_000_000_000
                                                                + m.header.stamp.nanosec), 1000)
        x = np.zeros(12)
        x[10] = 1.0

        def tick():
            now = node.get_clock().now().nanoseconds
            self.sent.append(now)
            odom.publish(convert.state_to_odometry(x, now, "map", "quad1/base_link"))
        node.create_timer(1.0 / ODOM_HZ, tick)
        self.ex = rt.SingleThreadedExecutor()
        self.ex.add_node(node)

    def spin_for(self, seconds, stop=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not stop():
            self.ex.spin_once(min(0.01, max(0.0, end - time.monotonic())))

    def measure(self, child, seconds: float) -> dict:
        """Spin ``seconds``: the odometry sent and answered in the window, the commands stamped in it,
        the node's CPU seconds, the window's wall seconds, whether the node lives at its end."""
        c0, t0, n0 = cpu_seconds(child.pid), time.monotonic(), self.node.get_clock().now().nanoseconds
        self.spin_for(seconds)
        c1, t1, n1 = cpu_seconds(child.pid), time.monotonic(), self.node.get_clock().now().nanoseconds
        alive = child.poll() is None
        self.spin_for(0.2)                                   # let the last answers of the window arrive
        sent = [t for t in self.sent if n0 <= t < n1]
        got = set(self.answered)
        return {"sent": len(sent), "answered": sum(1 for t in sent if t in got), "cpu_s": c1 - c0,
                "seconds": t1 - t0, "commands": sum(1 for t in self.answered if n0 <= t < n1), "alive": alive}


def _start_controller():
    """A real standalone controller_node process for vehicle ``NS`` on the wall clock."""
    from tsquad_bringup.graph.fleet import NodeSpec
    from tsquad_bringup.graph.processes import Child, child_env
    from tsquad_msgs_py.params_file import config_dir
    cfg = config_dir()
    logdir = Path(tempfile.mkdtemp(prefix="tsquad_flood_"))
    spec = NodeSpec("controller", NS, "tsquad_controller.controller_node",
                    [cfg / "quadrotor.yaml", cfg / "controller.yaml", cfg / "fleet.yaml",
                     cfg / "nodes" / "controller.yaml"], sim_time=False)
    return Child(spec, child_env("standalone"), logdir)


def _stop(child) -> tuple:
    """SIGINT to the node: (exit code or None, seconds to its exit, the wall time it was sent)."""
    ts, ts_wall = time.monotonic(), time.time()
    child.signal(signal.SIGINT)
    try:
        code = child.proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        code = None
    return code, time.monotonic() - ts, ts_wall


def _result(child, base: dict, flood: dict, code, shutdown_s: float, ts_wall: float, junk_out: str) -> dict:
    """The figures (module doc) from the two windows, the stop and the node's and junk process's output."""
    log = child.log_path.read_text(errors="replace")
    m = re.search(r"dropped malformed samples: " + re.escape(f"{NS}/odom") + r": (\d+)", log)
    # the node's reaction: destroy_node's summary line (log stamps are wall clock)
    r = re.search(r"\[WARN\] \[([0-9.]+)\] \[[^\]]*\]: input diagnostics", log)
    junk_stats = json.loads(junk_out) if junk_out.startswith("{") else {}
    junk_rate = junk_stats.get("junk_written", 0) / max(junk_stats.get("junk_seconds", 1.0), 1e-9)
    return {
        "node_alive_after_flood": flood["alive"],
        "exit_code": code,
        "junk_rate_hz": round(junk_rate),
        "junk_reported_dropped": int(m.group(1)) if m else 0,
        "baseline": {"commands_per_s": round(base["answered"] / base["seconds"], 1),
                     "answered_fraction": round(base["answered"] / max(base["sent"], 1), 4),
                     "cpu_percent": round(100 * base["cpu_s"] / base["seconds"], 1)},
        "flood": {"seconds": round(flood["seconds"], 2),
                  "commands_per_s": round(flood["commands"] / flood["seconds"], 1),
                  "answered_fraction": round(flood["answered"] / max(flood["sent"], 1), 4),
                  "cpu_percent": round(100 * flood["cpu_s"] / flood["seconds"], 1)},
        "sigint_to_exit_s": round(shutdown_s, 3),
        "sigint_to_destroy_node_s": round(float(r.group(1)) - ts_wall, 3) if r else None,
        "tracebacks_in_log": log.count("Traceback"),
        "log": str(child.log_path),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="flood duration, s")
    ap.add_argument("--rate", type=float, default=20000.0, help="junk samples per second")
    ap.add_argument("--baseline", type=float, default=3.0, help="real odometry only before the flood, s")
    a = ap.parse_args()
    from tsquad_msgs_py import runtime as rt

    child = _start_controller()
    rt.init([])
    d = _Driver()
    # start-up: wait (event: the first commands) until the controller answers
    d.spin_for(90, stop=lambda: len(d.answered) >= 50 or child.poll() is not None)
    if child.poll() is not None or len(d.answered) < 50:
        print(child.tail(40), file=sys.stderr)
        raise SystemExit("controller_node did not come up")
    base = d.measure(child, a.baseline)                      # (1) baseline
    # (2) flood: the junk process runs 3 s longer than the window, so SIGINT lands mid-flood
    junk = subprocess.Popen([sys.executable, __file__, "--junk-child", str(a.seconds + 3.0), str(a.rate)],
                            stdout=subprocess.PIPE, text=True)
    line = junk.stdout.readline().strip()
    if line != "FLOODING":
        raise SystemExit(f"junk process: {line!r}")
    d.spin_for(0.5)                                          # junk reaches the node
    flood = d.measure(child, a.seconds)
    code, shutdown_s, ts_wall = _stop(child)                 # (3) SIGINT while the junk still flows
    junk_out = junk.stdout.readline().strip()
    junk.wait(timeout=60)
    child.close()
    rt.shutdown()
    result = _result(child, base, flood, code, shutdown_s, ts_wall, junk_out)
    print(f"baseline: {result['baseline']}\nflood: {result['flood']}\njunk {result['junk_rate_hz']}/s, node "
          f"reported {result['junk_reported_dropped']} dropped; SIGINT -> destroy_node "
          f"{result['sigint_to_destroy_node_s']} s, -> exit {shutdown_s:.3f} s (code {code})")
    emit("flood", result)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--junk-child":
        junk_child(float(sys.argv[2]), float(sys.argv[3]))
    else:
        main()
