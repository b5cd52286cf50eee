"""Benchmark of the fleet across hosts (issue 9): one JSON object on the last line.

Sections (one function each, so other sections merge into the same object):

* ``shaper``: the userspace NFQUEUE shaper (``tsquad_bringup.net.shaper``) between two network
  namespaces of its own (a ground and a vehicle host, per-run names, removed at the end). UDP
  probes stamped with the wall clock (one kernel, one clock) go ground -> vehicle through a
  shaper asked for ``--delay`` ms:
  - ``p99_delay_error_ms``: p99 of |one-way latency − asked delay| at ``--rate`` packets/s
    (the graph's rate into one host is ~400-1000 packets/s; the error includes the kernel's
    and the receiver's part; shaper and receiver run real-time round-robin);
  - ``packets_per_s``: packets/s the shaper delivers (delayed) while offered a flood by one
    Python sender at normal priority; ``offered_per_s`` says what the sender managed — when the
    two are equal (``flood_delivered_fraction`` ≈ 1) the figure is a lower bound of the ceiling.
  Needs root and scripts/netns_setup.sh; without them the section says why and the JSON has
  ``"shaper": {"skipped": "<reason>"}``.
* ``delay`` (offline, no root): ``delay_margin_ms`` {none, predict} and ``radial_rms_cm``
  {nominal, delay150_loss10, delay150_loss10_none} at the top level, from the fast simulator's
  delay sweep over the thesis cases (``tsquad_formation.delay_sweep.delay_margin_summary``, the
  same as ``bench/delay_margin.py``; docs/delay.md).

The machine has 2 cores shared with other work: figures vary with load (say so next to them).
The object is also appended to bench/results/network.jsonl (bench/results.py).
Usage: python bench/network.py [--sections delay,shaper] [--delay 150] [--rate 1000] [--seconds 10]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results import emit  # bench/ is on sys.path: this file is run as a script

PROBE_PORT = 47999

RECEIVER = r"""
import os, socket, struct, sys, time
try:      # like the shaper: real-time, so the figure is the shaper's error, not this reader's wake-ups
    os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))
except OSError:
    pass
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
s.bind((sys.argv[1], int(sys.argv[2])))
print("ready", flush=True)
s.settimeout(float(sys.argv[3]))
out = open(sys.argv[4], "wb")
n = 0
try:
    while True:
        b = s.recv(64)
        now = time.time_ns()
        out.write(struct.pack("<qq", struct.unpack("<q", b[:8])[0], now))
        n += 1
except socket.timeout:
    pass
out.close()
print(n, flush=True)
"""

SENDER = r"""
import socket, struct, sys, time
addr, port, rate, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
pad = bytes(56)
n, t0 = 0, time.monotonic()
end = t0 + seconds
period = 1.0 / rate if rate > 0 else 0.0
nxt = t0
while True:
    now = time.monotonic()
    if now >= end:
        break
    if period and now < nxt:
        time.sleep(min(nxt - now, 0.001))
        continue
    s.sendto(struct.pack("<q", time.time_ns()) + pad, (addr, port))
    n += 1
    nxt += period
print(n, time.monotonic() - t0, flush=True)
"""


def _probe(plan, shaper_plan_path: Path, tmp: Path, rate: float, seconds: float) -> tuple[np.ndarray, dict, float]:
    """Start the shaper in the vehicle host, a receiver there, send probes from the ground."""
    from tsquad_bringup.net import netns
    veh, ground = plan.host("quad0"), plan.ground
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    shaper = subprocess.Popen(netns.exec_argv(veh.ns, [sys.executable, "-m", "tsquad_bringup.net.shaper",
                                                       str(shaper_plan_path)]),
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    assert shaper.stdout.readline().strip() == b"ready", shaper.stderr.read().decode()
    log = tmp / f"probe_{int(rate)}.bin"
    rx = subprocess.Popen(netns.exec_argv(veh.ns, [sys.executable, "-c", RECEIVER, veh.address, str(PROBE_PORT),
                                                   "2.0", str(log)]), stdout=subprocess.PIPE, env=env)
    assert rx.stdout.readline().strip() == b"ready"
    tx = subprocess.run(netns.exec_argv(ground.ns, [sys.executable, "-c", SENDER, veh.address, str(PROBE_PORT),
                                                    str(rate), str(seconds)]), capture_output=True, text=True,
                        env=env, check=True)
    sent, took = tx.stdout.split()
    rx.wait(timeout=seconds + 30)
    shaper.stdin.close()
    stats_line = shaper.stdout.read().decode().strip().splitlines()
    shaper.wait(timeout=10)
    stats = json.loads(stats_line[-1]) if stats_line else {}
    raw = np.frombuffer(log.read_bytes(), dtype="<i8").reshape(-1, 2)
    return raw, {"sent": int(sent), **stats}, float(took)


def shaper_section(delay_ms: float = 150.0, rate: float = 1000.0, seconds: float = 10.0) -> dict:
    """``{"p99_delay_error_ms", "packets_per_s", ...}`` of the shaper, or ``{"skipped": why}``."""
    from tsquad_bringup.net import netns
    from tsquad_bringup.net.hosts import netns_problem
    from tsquad_bringup.net.shaper import ShaperPlan
    why = netns_problem(shaping=True)
    if why:
        return {"skipped": why}
    plan = netns.plan(netns.new_run_id(), 1)
    netns.write_record(plan, "bench/network.py")
    try:
        netns.create(plan)
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            veh = plan.host("quad0")

            def shaper_plan(delay_s: float) -> Path:
                sp = ShaperPlan(veh.name, veh.address, veh.ifname, f"{netns.PREFIX}{plan.run_id}",
                                {"quad0": {"delay_s": delay_s, "jitter_s": 0.0, "loss": 0.0}},
                                {h.address: h.name for h in plan.hosts}, [], 0, seed=1)
                p = tmp / f"plan_{delay_s}.json"
                p.write_text(sp.to_json())
                return p

            # 1. delay accuracy at a graph-like rate
            raw, stats, _ = _probe(plan, shaper_plan(delay_ms / 1e3), tmp, rate, seconds)
            lat_ms = (raw[:, 1] - raw[:, 0]) / 1e6
            err = np.abs(lat_ms - delay_ms)
            accuracy = {"asked_delay_ms": delay_ms, "rate_per_s": rate, "probes": int(lat_ms.size),
                        "sent": stats.get("sent"),
                        "latency_ms": {"p50": round(float(np.percentile(lat_ms, 50)), 3),
                                       "p99": round(float(np.percentile(lat_ms, 99)), 3)},
                        "p50_delay_error_ms": round(float(np.percentile(err, 50)), 3),
                        "p99_delay_error_ms": round(float(np.percentile(err, 99)), 3),
                        "max_delay_error_ms": round(float(err.max()), 3)}
            # 2. throughput: a flood through the same shaper (same delay), delivered packets per second
            flood_s = min(seconds, 5.0)
            raw, stats, took = _probe(plan, shaper_plan(delay_ms / 1e3), tmp, 0.0, flood_s)
            span = (raw[-1, 1] - raw[0, 1]) / 1e9 if raw.shape[0] > 1 else 0.0
            out = {"p99_delay_error_ms": accuracy["p99_delay_error_ms"],
                   "packets_per_s": round(raw.shape[0] / span, 1) if span > 0 else 0.0,
                   "offered_per_s": round(stats["sent"] / took, 1),
                   "flood_delivered_fraction": round(raw.shape[0] / max(1, stats["sent"]), 4),
                   "accuracy": accuracy}
    finally:
        netns.destroy(plan.run_id, plan.namespaces)
    return out


def delay_section() -> dict:
    from tsquad_formation.delay_sweep import delay_margin_summary
    return delay_margin_summary(ops="original")


SECTIONS = {"delay": delay_section, "shaper": shaper_section}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sections", default="delay,shaper", help=f"comma-separated: {', '.join(SECTIONS)}")
    ap.add_argument("--delay", type=float, default=150.0, help="shaper: asked one-way delay, ms")
    ap.add_argument("--rate", type=float, default=1000.0, help="shaper: probe rate of the accuracy run, packets/s")
    ap.add_argument("--seconds", type=float, default=10.0, help="shaper: length of the accuracy run, s")
    args = ap.parse_args(argv)
    result: dict = {}
    for name in args.sections.split(","):
        name = name.strip()
        if name not in SECTIONS:
            print(f"bench/network.py: unknown section {name!r} (known: {', '.join(SECTIONS)})", file=sys.stderr)
            return 2
        t = time.monotonic()
        if name == "shaper":
            result[name] = shaper_section(args.delay, args.rate, args.seconds)
        else:
            result[name] = SECTIONS[name]()
        print(f"{name}: {json.dumps(result[name])} ({time.monotonic() - t:.1f} s)", file=sys.stderr)
        if name == "delay":                     # the format: its keys at the top level
            result.update(result.pop(name))
    result["machine"] = f"{os.cpu_count()} cores; load average (1, 5, 15 min) at the end " \
                        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}"
    emit("network", result, None if argv is None else ["bench/network.py", *argv])
    return 0


if __name__ == "__main__":
    sys.exit(main())
