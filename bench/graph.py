"""Benchmark of the node graph (standalone runtime, lock-step /clock at real time).

1. control-loop latency: odometry stamp (its publication in dynamics_node) -> the
   command answering it applied at the plant (received by dynamics_node), wall clock,
   p50/p99 over every vehicle of a 4-vehicle x flight, one process per node;
2. CPU per node at 100 Hz control (user+system time of each node process over the
   flight / wall time), same run;
3. the largest fleet that holds real time (real-time factor >= 0.97, no late clock step)
   at 100 Hz control: one process per node, and composed (one process per vehicle and
   the whole fleet in one process), fleets of 4, 8, 12, 16 vehicles.

Prints a line per run, then one JSON object on the last line:
{"latency_ms": {"p50", "p99"}, "cpu_per_node_pct", "max_vehicles_real_time", ...}.
Usage: python bench/graph.py [--quick] [--duration S]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from tsquad_msgs_py import LOOPBACK_CONFIG

os.environ.setdefault("CYCLONEDDS_URI", "file://" + LOOPBACK_CONFIG)
if "ROS_DOMAIN_ID" not in os.environ:       # a domain no concurrent tsquad run holds (lock file)
    from tsquad_msgs_py.domain import claim_into_environment
    claim_into_environment(201, 230)


def run(tmp: Path, vehicles: int, composition: str, duration: float, latency: bool = False) -> dict:
    from tsquad_bringup.launcher import run_launch
    out = tmp / f"{composition}_{vehicles}"
    params = {"dynamics": {"latency_log": str(out / "latency_{ns}.txt")}} if latency else None
    out.mkdir(parents=True, exist_ok=True)
    code = run_launch("x", followers=vehicles - 1, duration=duration, runtime="standalone", out=str(out),
                      real_time_factor=1.0, quiet=True, composition=composition, node_params=params,
                      discovery_timeout=240.0)
    m = json.loads((out / "metrics.json").read_text()) if code == 0 else {}
    lat = np.concatenate([np.loadtxt(f, ndmin=1) for f in out.glob("latency_*.txt")]) if latency else None
    rtf = m.get("real_time_factor") or 0.0
    res = {"vehicles": vehicles, "composition": composition, "exit_code": code, "real_time_factor": rtf,
           "late_clock_steps": m.get("late_clock_steps"), "processes": m.get("processes"),
           "cpu_per_node_pct": m.get("cpu_pct_per_node_mean"), "agreement_m": m.get("agreement"),
           "holds_real_time": bool(code == 0 and rtf >= 0.97 and (m.get("late_clock_steps") or 0) == 0)}
    if lat is not None and lat.size:
        res["latency_ms"] = {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99)),
                             "samples": int(lat.size)}
    if m:
        by_kind: dict = {}
        for fqn, pct in (m.get("cpu_pct_per_process") or {}).items():
            by_kind.setdefault(fqn.rsplit("/", 1)[-1], []).append(pct)
        res["cpu_pct_by_node_kind"] = {k: round(float(np.mean(v)), 2) for k, v in by_kind.items()}
    print(json.dumps(res), flush=True)
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=8.0, help="sim seconds per run")
    ap.add_argument("--quick", action="store_true", help="only 4 and 8 vehicles")
    ap.add_argument("--sizes", default=None, help="comma-separated fleet sizes (default 4,8,12,16)")
    ap.add_argument("--compositions", default="none,vehicle,fleet,split",
                    help="process layouts to try (tsquad launch --composition)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")] if args.sizes else ([4, 8] if args.quick else [4, 8, 12, 16])
    with tempfile.TemporaryDirectory(prefix="tsquad_bench_graph_") as d:
        tmp = Path(d)
        base = run(tmp, 4, "none", args.duration, latency=True)
        best = {}
        for comp in args.compositions.split(","):
            best[comp] = 0
            for n in sizes:
                r = base if (comp == "none" and n == 4) else run(tmp, n, comp, args.duration)
                if not r["holds_real_time"]:
                    break
                best[comp] = n
    summary = {
        "latency_ms": {"p50": round(base["latency_ms"]["p50"], 3), "p99": round(base["latency_ms"]["p99"], 3)},
        "cpu_per_node_pct": base["cpu_per_node_pct"],
        "cpu_pct_by_node_kind": base.get("cpu_pct_by_node_kind"),
        "max_vehicles_real_time": max(best.values()),
        "max_vehicles_real_time_by_composition": best,
        "control_rate_hz": 100.0, "physics_rate_hz": 500.0, "cores": os.cpu_count(),
    }
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
