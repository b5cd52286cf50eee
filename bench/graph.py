"""Benchmark of the node graph (lock-step /clock at real time, 100 Hz control, 500 Hz physics).

Figure sets (``--set``; one command each, JSON on the last line):

* ``targets`` (default, ~6 min on 2 cores): the issue-13 targets —
  1. control-loop latency: odometry stamp (its publication in dynamics_node) -> the command
     answering it received by dynamics_node, wall clock, p50/p99 over every vehicle of a
     4-vehicle x flight one process per node (``latency_ms``), and the same at 16 vehicles
     (``latency_ms_16``);
  2. CPU per node of a 4-vehicle flight one process per node without the latency log (user+system
     time of each node process over the flight / wall time, all threads, Cyclone's included), the
     median of three flights (``cpu_per_node_pct_flights``: each of them, sorted);
     ``cpu_per_node_pct_latency_run`` is the same for the timed flight of 1., whose plants take
     each command on arrival to time it;
  3. the largest fleet holding real time (real-time factor >= 0.97, no late clock step) and the
     formation targets (``formation_check``) in the launcher's default layout
     (``max_vehicles_real_time``; sizes 4, 8, 16, 24, 32) and with the fleet split over the cores
     (``max_vehicles_real_time_composed``; 16, 24, 32, 40, 48), with the formation metrics of the
     largest such runs (``formation_at_max``); a resized fleet starts a few cm from its slots (``run``);
* ``scaling`` (~12 min): messages/s, CPU (all processes, % of one core), CPU per node and
  real-time factor for 4, 8, 16, 32 vehicles in each layout (none, vehicle, fleet, split), as a
  markdown table (docs/performance.md's) and JSON;
* ``startup`` (~2 min): node ready time (process start -> first log line and every input
  subscription matched) per node kind, best and worst of 5, with the CPU time the process used to
  its first log line (which a busy machine stretches least), and a 41-vehicle (40-follower) fleet
  in the default layout: time from the launch to the clock starting, and whether it flew;
* ``all``: the three.

Every set also prints ``machine_before`` and ``machine_after`` (``results.machine()``): this VM's speed
moves by 2.5x within an hour, more than any change to the code, so a figure is read beside its hour.
The summary is appended to ``bench/results/graph.jsonl`` (``bench/results.py``).

``--runtime rclpy`` runs a set on rclpy (ROS 2 sourced); with ``--runtime both`` (the default
when rclpy imports) ``targets`` also runs on rclpy in a child process and its figures are printed
beside the standalone ones (``"rclpy": {...}``). Usage:
``python bench/graph.py [--set targets|scaling|startup|all] [--runtime standalone|rclpy|both] [--duration S]``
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
from results import emit, machine  # bench/ is on sys.path: this file is run as a script

from tsquad_bringup.graph.processes import cpu_seconds
from tsquad_msgs_py import LOOPBACK_CONFIG

os.environ.setdefault("CYCLONEDDS_URI", "file://" + LOOPBACK_CONFIG)
if "ROS_DOMAIN_ID" not in os.environ:       # a domain no concurrent tsquad run holds (lock file)
    from tsquad_msgs_py.domain import claim_into_environment
    claim_into_environment(201, 230)

LAYOUTS = ("none", "vehicle", "fleet", "split")
#: flights whose median is ``cpu_per_node_pct`` (its spread from one flight to the next is wider than a change)
CPU_FLIGHTS = 3


def run(tmp: Path, vehicles: int, composition: str, duration: float, runtime: str, latency: bool = False,
        timeout: float = 240.0) -> dict:
    """One flight of the x scenario with ``vehicles`` (leader + followers); its figures as a dict.

    x's own 3 followers start where the thesis starts them; a resized fleet starts a few cm from its
    formation's slots as they do (``--starts formation``), so its 6 s flight measures how the graph
    holds the formation at that size (from random starts it would measure the law gathering them,
    tens of seconds, offline as in the graph)."""
    from tsquad_bringup.launcher import LaunchOptions, run_launch
    from tsquad_formation.scenario import load_scenario
    starts = "auto" if vehicles == load_scenario("x").n_vehicles else "formation"
    out = tmp / f"{runtime}_{composition}_{vehicles}"
    params = {"dynamics": {"latency_log": str(out / "latency_{ns}.txt")}} if latency else None
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    code = run_launch(LaunchOptions("x", followers=vehicles - 1, starts=starts, duration=duration, runtime=runtime,
                                    out=str(out), real_time_factor=1.0, quiet=True, composition=composition,
                                    node_params=params, discovery_timeout=timeout))
    m = json.loads((out / "metrics.json").read_text()) if code == 0 else {}
    lat = (np.concatenate([np.loadtxt(f, ndmin=1) for f in out.glob("latency_*.txt")])
           if latency and code == 0 else None)
    rtf = m.get("real_time_factor") or 0.0
    cpu = m.get("cpu_pct_per_process") or {}
    res = {"vehicles": vehicles, "composition": composition, "runtime": runtime, "exit_code": code,
           "real_time_factor": round(rtf, 3), "late_clock_steps": m.get("late_clock_steps"),
           "processes": m.get("processes"), "discovery_s": m.get("discovery_s"),
           "cpu_per_node_pct": m.get("cpu_pct_per_node_mean"),
           # CPU per simulated second (= CPU % at real time): what a busy machine disturbs least
           "cpu_per_node_pct_at_rt": round(m["cpu_pct_per_node_mean"] / rtf, 2) if m.get("cpu_pct_per_node_mean")
           and rtf else None,
           "cpu_total_pct": round(sum(cpu.values()), 1) if cpu else None,
           "messages_per_s": m.get("messages_per_s"), "agreement_m": m.get("agreement"),
           "holds_real_time": bool(code == 0 and rtf >= 0.97 and (m.get("late_clock_steps") or 0) == 0),
           "wall_s": round(time.monotonic() - t0, 1)}
    if lat is not None and lat.size:
        res["latency_ms"] = {"p50": round(float(np.percentile(lat, 50)), 3),
                             "p99": round(float(np.percentile(lat, 99)), 3), "samples": int(lat.size)}
    if m:
        by_kind: dict = {}
        for fqn, pct in cpu.items():
            by_kind.setdefault(fqn.rsplit("/", 1)[-1], []).append(pct)
        res["cpu_pct_by_node_kind"] = {k: round(float(np.mean(v)), 2) for k, v in by_kind.items()}
        res["formation"] = formation_check(m)
    print(json.dumps(res), flush=True)
    return res


def formation_check(m: dict) -> dict:
    """The flight's formation metrics against the formation targets (radial and spacing RMS < 5 cm,
    no two vehicles closer than the separation floor 0.5·min(R, d): ``within_5cm``,
    ``above_separation_floor``) and against the offline simulation of the same graph (same law, rates
    and starts, no middleware: ``max_diff_to_offline_m``); ``ok`` when all three hold, the last to
    1 mm."""
    off = m.get("offline_graph_sim") or {}
    keys = ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m")
    out = {k: m.get(k) for k in keys}
    out["offline"] = {k: off.get(k) for k in keys}
    out["separation_floor_m"] = m.get("separation_floor_m")
    diff = max((abs(m[k] - off[k]) for k in keys if isinstance(m.get(k), float) and isinstance(off.get(k), float)),
               default=float("inf"))
    out["max_diff_to_offline_m"] = diff
    out["within_5cm"] = bool((m.get("radial_error_rms_m") or 1) < 0.05 and (m.get("spacing_error_rms_m") or 1) < 0.05)
    floor = m.get("separation_floor_m") or 0
    out["above_separation_floor"] = bool((m.get("min_separation_m") or 0) >= floor)
    out["ok"] = bool(diff < 1e-3 and out["within_5cm"] and out["above_separation_floor"])
    return out


def largest(tmp, sizes, layout, duration, runtime, first=None) -> tuple[int, dict | None]:
    """Grow the fleet until a size does not hold real time or misses the formation targets
    (``formation_check``); (largest that did both, its run)."""
    best, best_run = 0, None
    for n in sizes:
        r = first if (first is not None and n == first["vehicles"]) else run(tmp, n, layout, duration, runtime)
        if not (r["holds_real_time"] and (r.get("formation") or {}).get("ok")):
            break
        best, best_run = n, r
    return best, best_run


def set_targets(tmp: Path, duration: float, runtime: str) -> dict:
    from tsquad_bringup.graph.fleet import DEFAULT_COMPOSITION
    timed = run(tmp, 4, "none", duration, runtime, latency=True)
    # CPU from flights without the latency log: to time each command the plant takes it on arrival
    # (an extra wake-up per step); flying, it reads it at its next step (dynamics_node). The median
    # of CPU_FLIGHTS: the same code gave 1.9-4.2 % per node in flights a minute apart on this VM
    bases = sorted((run(tmp, 4, "none", duration, runtime) for _ in range(CPU_FLIGHTS)),
                   key=lambda r: r["cpu_per_node_pct"] if r["cpu_per_node_pct"] is not None else float("inf"))
    base = bases[len(bases) // 2]
    r16 = run(tmp, 16, "none", duration, runtime, latency=True)
    first = r16 if DEFAULT_COMPOSITION == "none" else None
    best, best_run = largest(tmp, [4, 8, 16, 24, 32], DEFAULT_COMPOSITION, duration, runtime, first)
    best_c, best_c_run = largest(tmp, [16, 24, 32, 40, 48], "split", duration, runtime)
    return {
        "runtime": runtime,
        "latency_ms": {k: (timed.get("latency_ms") or {}).get(k) for k in ("p50", "p99")},
        "latency_ms_16": {k: (r16.get("latency_ms") or {}).get(k) for k in ("p50", "p99")},
        "cpu_per_node_pct": base["cpu_per_node_pct"],
        "cpu_per_node_pct_at_rt": base["cpu_per_node_pct_at_rt"],
        "cpu_per_node_pct_flights": [r["cpu_per_node_pct"] for r in bases],
        "cpu_pct_by_node_kind": base.get("cpu_pct_by_node_kind"),
        "cpu_per_node_pct_latency_run": timed["cpu_per_node_pct"],
        "real_time_factor_16_none": r16["real_time_factor"],
        "default_composition": DEFAULT_COMPOSITION,
        "max_vehicles_real_time": best,
        "max_vehicles_real_time_composed": best_c,
        "formation_at_max": {DEFAULT_COMPOSITION: best_run and best_run.get("formation"),
                             "split": best_c_run and best_c_run.get("formation")},
        "control_rate_hz": 100.0, "physics_rate_hz": 500.0, "cores": os.cpu_count(),
    }


def set_scaling(tmp: Path, duration: float, runtime: str, sizes=(4, 8, 16, 32)) -> dict:
    rows = []
    for layout in LAYOUTS:
        for n in sizes:
            rows.append(run(tmp, n, layout, duration, runtime))
    lines = ["| layout | vehicles | processes | messages/s | CPU, all processes [% of a core] | CPU per node [%] "
             "| real-time factor | late steps | agreement [m] |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['composition']} | {r['vehicles']} | {r['processes']} | {r['messages_per_s']} | "
                     f"{r['cpu_total_pct']} | {r['cpu_per_node_pct']} | {r['real_time_factor']} | "
                     f"{r['late_clock_steps']} | {_fmt(r['agreement_m'])} |")
    print("\n".join(lines), flush=True)
    return {"runtime": runtime, "scaling": [{k: r[k] for k in ("composition", "vehicles", "processes",
                                                             "messages_per_s", "cpu_total_pct", "cpu_per_node_pct",
                                                             "real_time_factor", "late_clock_steps",
                                                             "holds_real_time")} for r in rows]}


def _fmt(v):
    return "—" if v is None else f"{v:.1e}"


# --- start-up -------------------------------------------------------------------------------------
def _node_commands(runtime: str):
    from tsquad_msgs_py.params_file import config_dir
    c = config_dir()
    q, f, n = str(c / "quadrotor.yaml"), str(c / "fleet.yaml"), c / "nodes"
    return {
        "controller": (["tsquad_controller.controller_node", "-r", "__ns:=/quad1", "--params-file", q,
                        "--params-file", str(c / "controller.yaml"), "--params-file", f,
                        "--params-file", str(n / "controller.yaml")], ["/quad1/odom", "/quad1/reference"]),
        "dynamics": (["tsquad_dynamics.dynamics_node", "-r", "__ns:=/quad1", "--params-file", q, "--params-file", f,
                      "--params-file", str(n / "dynamics.yaml")], ["/quad1/cmd_wrench"]),
        "formation": (["tsquad_formation.formation_node", "-r", "__ns:=/quad1", "--params-file", f,
                       "--params-file", str(n / "formation.yaml"), "-p", "scenario:=x", "-p", "index:=1"],
                      ["/quad0/odom", "/quad0/reference"]),
        "leader": (["tsquad_formation.leader_node", "-r", "__ns:=/quad0", "--params-file", f,
                    "--params-file", str(n / "leader.yaml"), "-p", "scenario:=x"], []),
    }


def node_ready(runtime: str, repeats: int = 5) -> dict:
    """Process start -> its first log line, and -> every input topic matched (our publishers see its
    readers), per node kind; the ready time is the later of the two."""
    from tsquad_msgs_py import msg as M
    from tsquad_msgs_py import runtime as rt
    types = {"odom": M.Odometry, "reference": M.MultiDOFJointTrajectory, "cmd_wrench": M.WrenchStamped}
    node = rt.Node("bench_ready")
    out = {}
    env = dict(os.environ, TSQUAD_RUNTIME=runtime)
    for kind, (argv, inputs) in _node_commands(runtime).items():
        pubs = [node.create_publisher(types[t.rsplit("/", 1)[-1]], t, 10) for t in inputs]
        times = []
        for _ in range(repeats):
            t0 = time.monotonic()
            p = subprocess.Popen([sys.executable, "-m", argv[0], "--ros-args", *argv[1:]], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            line = p.stdout.readline()
            t_log = time.monotonic() - t0
            cpu_log = cpu_seconds(p.pid, float("nan"))           # CPU to the first log line: what load does not stretch
            for pub in pubs:          # event-driven: publication-matched status
                if hasattr(pub, "wait_for_subscribers"):
                    pub.wait_for_subscribers(1, 10.0)
                else:
                    while pub.get_subscription_count() < 1 and time.monotonic() - t0 < 10:
                        time.sleep(0.002)
            t_ready = time.monotonic() - t0
            p.terminate()
            p.wait()
            times.append((t_log, t_ready, "[INFO]" in line, cpu_log))
        out[kind] = {"first_log_s": [round(min(t[0] for t in times), 3), round(max(t[0] for t in times), 3)],
                     "ready_s": [round(min(t[1] for t in times), 3), round(max(t[1] for t in times), 3)],
                     "cpu_to_first_log_s": [round(min(t[3] for t in times), 3), round(max(t[3] for t in times), 3)],
                     "logged_info": all(t[2] for t in times)}
        for pub in pubs:
            node.destroy_publisher(pub)
        print(json.dumps({kind: out[kind]}), flush=True)
    node.destroy_node()
    return out


def set_startup(tmp: Path, runtime: str) -> dict:
    from tsquad_bringup.graph.fleet import DEFAULT_COMPOSITION
    from tsquad_msgs_py import runtime as rt
    rt.init(["bench"], runtime=runtime)
    try:
        ready = node_ready(runtime)
    finally:
        rt.shutdown()
    big = run(tmp, 41, DEFAULT_COMPOSITION, 4.0, runtime, timeout=120.0)
    return {"runtime": runtime, "node_ready_s": ready,
            "fleet_40_followers": {"composition": DEFAULT_COMPOSITION, "processes": big["processes"],
                                   "up_s": big["discovery_s"], "flew": big["exit_code"] == 0,
                                   "real_time_factor": big["real_time_factor"]}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="targets", choices=("targets", "scaling", "startup", "all"))
    ap.add_argument("--duration", type=float, default=6.0, help="sim seconds per flight")
    ap.add_argument("--runtime", default="auto", choices=("auto", "standalone", "rclpy", "both"),
                    help="auto: both when rclpy imports, else standalone")
    args = ap.parse_args()
    runtime = args.runtime
    if runtime == "auto":
        try:
            import rclpy  # noqa: F401
            runtime = "both"
        except ImportError:
            runtime = "standalone"
    here = "rclpy" if runtime == "rclpy" else "standalone"
    os.environ["TSQUAD_RUNTIME"] = here
    t0 = time.monotonic()
    summary: dict = {"machine_before": machine()}
    with tempfile.TemporaryDirectory(prefix="tsquad_bench_graph_") as d:
        tmp = Path(d)
        if args.set in ("targets", "all"):
            summary.update(set_targets(tmp, args.duration, here))
        if args.set in ("scaling", "all"):
            summary.update(set_scaling(tmp, args.duration, here))
        if args.set in ("startup", "all"):
            summary.update(set_startup(tmp, here))
    if runtime == "both" and args.set in ("targets", "all"):
        child = subprocess.run([sys.executable, __file__, "--set", "targets", "--runtime", "rclpy",
                                "--duration", str(args.duration)], capture_output=True, text=True,
                               env=dict(os.environ, TSQUAD_RUNTIME="rclpy", TSQUAD_BENCH_RECORD="0"))
        lines = child.stdout.strip().splitlines()
        try:
            summary["rclpy"] = json.loads(lines[-1])
        except (IndexError, json.JSONDecodeError):
            summary["rclpy"] = {"error": f"exit {child.returncode}: {child.stderr[-500:]}"}
    summary["machine_after"] = machine()
    summary["bench_wall_s"] = round(time.monotonic() - t0, 1)
    emit("graph", summary, machine_figures={k: summary[k] for k in ("machine_before", "machine_after")})
    return 0


if __name__ == "__main__":
    sys.exit(main())
