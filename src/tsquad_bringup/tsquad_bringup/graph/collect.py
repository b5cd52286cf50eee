"""After the flight: ``metrics.json`` (the formation metrics of the graph's flight, ``agreement`` with
the offline simulation of the graph, timing, what the node logs say) and the plots.

The hosts' and the faults' entries come from the flight's hooks (``graph.hooks``).
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from .flight import Flight

#: what ``tsquad launch`` prints of metrics.json
SUMMARY_KEYS = ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m", "leader_tracking_rms_m",
                "settle_time_s", "agreement", "real_time_factor")


def collect(f: Flight) -> dict:
    """Measure the flight, write metrics.json and the plots to ``f.out_dir``, print the summary;
    returns the metrics."""
    from . import metrics as gm
    if f.monitor.records is not None:
        bad = f.monitor.load_records()
        if bad:
            print(f"tsquad launch: warning: no record from {', '.join(bad)}", file=sys.stderr)
    graph = f.net.result(f.monitor) if f.net.wall else f.monitor.result(f.sc, f.ops, f.wall_fly)
    offline = gm.simulate_graph(f.sc, f.ops, duration=f.duration, plant=f.plant, specs=f.specs)
    extra = {**run_figures(f), **f.net.metrics(graph)}
    if f.supervisor is not None:
        extra.update(f.supervisor.metrics(graph, offline))
    metrics = gm.write_outputs(f.out_dir, graph, offline, extra)
    if not f.quiet:
        _print_summary(f, metrics)
    return metrics


def run_figures(f: Flight) -> dict:
    """The run's own entries of metrics.json: layout, timing, rates, CPU, what the node logs say."""
    from .metrics import load_rates
    logs = log_figures(f.children)
    rates = load_rates(specs=f.specs)          # what the nodes were given, as the offline twin reads it
    cpu = f.cpu_pct
    taken = logs["samples_taken"]
    return {"runtime": f.runtime, "ops": f.ops, "scenario": f.sc.name, "nodes": len(f.expected) + 1,
            "processes": len(f.children), "composition": f.composition, "duration_s": f.duration,
            # sim time over wall time between the first and the final step the launcher saw
            "real_time_factor": f.sim_flown / f.wall_fly if f.wall_fly > 0 else None,
            "flight_wall_s": round(f.wall_fly, 3),
            "discovery_s": round(f.discovery_s, 3),
            "late_clock_steps": late_steps(f.clock.log_path) if f.clock is not None else None,
            "messages_per_s": round(taken / f.wall_fly, 1) if taken and f.wall_fly > 0 else None,
            "node_warnings": logs["warnings"], "malformed_samples": logs["malformed"], "cpu_pct_per_process": cpu,
            "cpu_pct_per_node_mean": (round(sum(v for k, v in cpu.items() if k != "/clock")
                                            / max(1, len(f.expected)), 2) if cpu else None),
            "rates_hz": {"physics": rates.physics_hz, "control": f.monitor.rate_hz,
                         "leader_reference": rates.leader_hz, "formation": rates.formation_hz},
            "agreement_reference": "offline simulation of the graph (graph.metrics.simulate_graph): same "
                                   "rates, same node functions, same node parameters",
            "record": str(f.record) if f.record else None, "recording_missing_final": f.recording_missing}


def _print_summary(f: Flight, metrics: dict) -> None:
    print(json.dumps({k: metrics.get(k) for k in SUMMARY_KEYS}, indent=2))
    if f.supervisor is not None and f.faults:
        print(f.supervisor.table(metrics))
    if f.net.wall:
        net = {k: metrics["network"][k] for k in ("link", "pose_age_ms", "delivered_fraction")}
        print(json.dumps({"network": net, "partitions": metrics["partitions"]}, indent=2))
    print(f"tsquad launch: wrote {f.out_dir / 'metrics.json'}" + (f" and {f.record}" if f.record else ""),
          file=sys.stderr)


def log_figures(children) -> dict:
    """From every child's log: ``warnings`` {fqn: [WARN] lines}, ``malformed`` {fqn: {topic: n}} and
    ``samples_taken`` (all processes together)."""
    warnings, malformed, taken = {}, {}, 0
    for c in children:
        try:
            text = c.log_path.read_text(errors="replace")
        except OSError:
            continue
        warnings[c.spec.fqn] = text.count("[WARN]")
        taken += samples_taken(text)
        bad = malformed_counts(text)
        if bad:
            malformed[c.spec.fqn] = bad
    return {"warnings": warnings, "malformed": malformed, "samples_taken": taken}


def samples_taken(log_text: str) -> int:
    """Samples the nodes of a process took from DDS, from their shutdown lines (standalone runtime:
    ``inputs: N samples taken on K subscriptions``; 0 on rclpy, which does not count them)."""
    return sum(int(n) for n in re.findall(r"inputs: (\d+) samples taken on", log_text))


def malformed_counts(log_text: str) -> dict:
    """{topic: dropped malformed samples} from a node's shutdown diagnostic (standalone runtime:
    ``input diagnostics: dropped malformed samples: /quad1/odom: 12 (last: ...); ...``)."""
    out: dict = {}
    for line in re.findall(r"input diagnostics: dropped malformed samples: (.*)", log_text):
        for topic, n in re.findall(r"(?:^|; )(\S+): (\d+) \(last:", line):
            out[topic] = out.get(topic, 0) + int(n)
    return out


def late_steps(log_path: Path) -> int | None:
    """The lock-step clock's count of late steps, from its log's last ``N late steps`` line."""
    try:
        text = log_path.read_text(errors="replace")
    except OSError:
        return None
    m = re.findall(r"(\d+) late steps", text)
    return int(m[-1]) if m else None
