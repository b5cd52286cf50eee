"""The delay margin of the formation law, offline (issue 9; docs/delay.md).

Flies the thesis cases over the modelled network (``fleet_sim.simulate(..., comm=…)``, each
follower's inputs delayed by U[delay ± jitter] and lost with probability ``loss`` per message and
link, at the graph's rates) for a range of one-way delays, with the law as printed
(``compensation: none``) and with ``predict``, and finds the **delay margin**: the largest swept
delay up to which (at it and at every smaller swept delay) the radial RMS stays below
``RADIAL_LIMIT_M`` and the minimum separation at or above ``SEPARATION_FACTOR``·min(R, d) on every
case. ``run_delay_sweep`` writes ``delay_sweep.csv``, ``metrics.json`` and ``delay_margin.png``;
``delay_margin_summary`` is what ``bench/delay_margin.py`` prints; ``offline_comm_metrics`` is the
offline twin of one graph flight over an impaired network (to compare with ``tsquad launch``).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from .delay import COMPENSATIONS, graph_comm_settings
from .delay_targets import RADIAL_LIMIT_M, SEPARATION_FACTOR, separation_limit

__all__ = [
    "SWEEP_CASES", "DEFAULT_DELAYS_MS", "RADIAL_LIMIT_M", "SEPARATION_FACTOR", "SWEEP_TIMEOUT_S", "separation_limit",
    "offline_comm_metrics", "sweep_rows", "margins", "at_delay", "write_csv", "run_delay_sweep", "graph_point",
    "delay_margin_summary",
]


SWEEP_CASES = ("x", "xy", "xyz")
DEFAULT_DELAYS_MS = tuple(range(0, 601, 25))
#: input timeout of the sweep: above every swept delay + jitter, so the timeout (a dead-link
#: failsafe) does not decide the margin; the shipped 0.2 s would cut every input off beyond it
SWEEP_TIMEOUT_S = 1.0


def offline_comm_metrics(scenario, comm=None, ops: str = "original", closed_loop=None) -> dict:
    """The formation metrics (``formation_metrics``) of one offline flight of ``scenario`` (name,
    path or Scenario) over the network ``comm`` (a ``delay.CommSettings``; None: ideal), plus
    ``comm`` (settings and what crossed the modelled links: ages, delivered fraction)."""
    from .fleet_sim import simulate
    from .formation_metrics import formation_metrics
    from .scenario import Scenario, load_scenario

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    r = simulate(sc, ops, comm=comm, closed_loop=closed_loop)
    m = formation_metrics(r)
    m["separation_limit_m"] = separation_limit(sc)
    m["comm"] = r.comm
    return m


def _row(case, mode, delay_ms, seed, m) -> dict:
    lim = m["separation_limit_m"]
    rad = m["radial_error_rms_m"]
    ok = rad is not None and rad < RADIAL_LIMIT_M and m["min_separation_m"] >= lim
    return {"case": case, "compensation": mode, "delay_ms": float(delay_ms), "seed": int(seed),
            "radial_rms_cm": None if rad is None else 100.0 * rad,
            "spacing_rms_cm": None if m["spacing_error_rms_m"] is None else 100.0 * m["spacing_error_rms_m"],
            "radial_max_cm": None if m.get("radial_error_max_m") is None else 100.0 * m["radial_error_max_m"],
            "min_separation_m": m["min_separation_m"], "separation_limit_m": lim,
            "pose_age_p50_ms": (m["comm"] or {}).get("pose_age_ms", {}).get("p50"),
            "delivered_fraction": (m["comm"] or {}).get("delivered_fraction"), "pass": bool(ok)}


def sweep_rows(cases=SWEEP_CASES, delays_ms=DEFAULT_DELAYS_MS, jitter_ms: float = 20.0, loss: float = 0.1,
               modes=COMPENSATIONS, ops: str = "original", timeout_s: float = SWEEP_TIMEOUT_S, seeds=(0,),
               progress=None) -> list[dict]:
    """One row per (case, compensation, delay, seed): radial / spacing RMS (cm), min separation (m),
    its limit, the modelled pose age p50 and delivered fraction, and whether both targets hold."""
    from tsquad_controller.closed_loop import make_closed_loop

    cl = make_closed_loop(ops, plant="nonlinear")
    rows = []
    for case in cases:
        for mode in modes:
            for d in delays_ms:
                for seed in seeds:
                    comm = graph_comm_settings(d * 1e-3, jitter_ms * 1e-3, loss, mode, seed, timeout_s=timeout_s)
                    rows.append(_row(case, mode, d, seed, offline_comm_metrics(case, comm, ops, cl)))
                if progress:
                    progress(f"{case} {mode} {d:g} ms: radial RMS {rows[-1]['radial_rms_cm']:.2f} cm, "
                             f"min sep {rows[-1]['min_separation_m']:.3f} m")
    return rows


def margins(rows) -> dict:
    """{"per_case": {case: {mode: ms}}, "delay_margin_ms": {mode: ms}} — per case the largest swept
    delay with every row at it and below passing (None if the smallest fails); over cases the
    smallest. ``at_sweep_end``: modes whose margin is the largest delay swept (true margin ≥)."""
    cases = sorted({r["case"] for r in rows})
    modes = [m for m in COMPENSATIONS if any(r["compensation"] == m for r in rows)]
    per: dict = {c: {} for c in cases}
    top = max(r["delay_ms"] for r in rows)
    for c in cases:
        for mode in modes:
            sel = [r for r in rows if r["case"] == c and r["compensation"] == mode]
            margin = None
            for d in sorted({r["delay_ms"] for r in sel}):
                if all(r["pass"] for r in sel if r["delay_ms"] == d):
                    margin = d
                else:
                    break
            per[c][mode] = margin
    overall = {}
    for mode in modes:
        vals = [per[c][mode] for c in cases]
        overall[mode] = None if any(v is None for v in vals) else min(vals)
    return {"per_case": per, "delay_margin_ms": overall,
            "at_sweep_end": [m for m in modes if overall[m] is not None and overall[m] >= top]}


def at_delay(rows, delay_ms: float) -> dict:
    """{case: {mode: {radial_rms_cm, min_separation_m, pass}}} at one swept delay (worst seed)."""
    out: dict = {}
    for r in rows:
        if abs(r["delay_ms"] - delay_ms) > 1e-9:
            continue
        cur = out.setdefault(r["case"], {}).get(r["compensation"])
        if cur is None or (r["radial_rms_cm"] or math.inf) > (cur["radial_rms_cm"] or math.inf):
            out[r["case"]][r["compensation"]] = {k: r[k] for k in ("radial_rms_cm", "min_separation_m",
                                                                   "separation_limit_m", "pass")}
    return out


def write_csv(rows, path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def run_delay_sweep(out_dir, cases=SWEEP_CASES, delays_ms=DEFAULT_DELAYS_MS, jitter_ms: float = 20.0,
                    loss: float = 0.1, ops: str = "original", timeout_s: float = SWEEP_TIMEOUT_S, seeds=(0,),
                    plots: bool = True, graph_points=None, progress=None) -> dict:
    """The sweep (``sweep_rows``) written to ``out_dir``: ``delay_sweep.csv`` (the rows),
    ``metrics.json`` (settings, margins, the 150 ms point, the undelayed nominal run) and
    ``delay_margin.png`` (``delay_plots.plot_delay_margin``, with ``graph_points`` overlaid)."""
    import time

    from tsquad_controller.results import write_json

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = sweep_rows(cases, delays_ms, jitter_ms, loss, COMPENSATIONS, ops, timeout_s, seeds, progress)
    wall = time.perf_counter() - t0
    nominal = {c: 100.0 * offline_comm_metrics(c, None, ops)["radial_error_rms_m"] for c in cases}
    summary = {"settings": {"cases": list(cases), "delays_ms": [float(d) for d in delays_ms],
                            "jitter_ms": float(jitter_ms), "loss": float(loss), "ops": ops,
                            "input_timeout_s": float(timeout_s), "seeds": [int(s) for s in seeds],
                            "radial_limit_cm": 100.0 * RADIAL_LIMIT_M, "separation_factor": SEPARATION_FACTOR,
                            "rates": {k: v for k, v in graph_comm_settings().as_dict().items() if k.endswith("_hz")}},
               **margins(rows), "nominal_radial_rms_cm": nominal,
               "at_150ms": at_delay(rows, 150.0) if any(r["delay_ms"] == 150.0 for r in rows) else None,
               "wall_s": wall, "runs": len(rows)}
    write_csv(rows, out / "delay_sweep.csv")
    if graph_points:
        summary["graph_points"] = list(graph_points)
    if plots:
        from .delay_plots import plot_delay_margin
        summary["plots"] = [plot_delay_margin(rows, out / "delay_margin.png", graph_points).name]
    write_json(out / "metrics.json", summary)
    return summary


def graph_point(path) -> dict:
    """One measured point for ``plot_delay_margin`` from a ``tsquad launch --hosts netns`` (or
    ``--clock wall``) ``metrics.json``: ``case`` (its scenario), ``compensation`` (the formation
    nodes' ``delay_compensation``), ``delay_ms``/``jitter_ms``/``loss`` (the worst follower link),
    ``radial_rms_cm``, ``min_separation_m``, ``source``. ValueError naming the file and the field
    when it is not such a flight."""
    import json

    path = Path(path)
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable metrics.json ({exc})") from None
    net = m.get("network") if isinstance(m, dict) else None
    if not isinstance(net, dict) or not isinstance(net.get("link"), dict):
        raise ValueError(f"{path}: field 'network.link': missing (not a wall-clock flight of tsquad launch)")
    comp = net.get("delay_compensation")
    if comp not in COMPENSATIONS:
        raise ValueError(f"{path}: field 'network.delay_compensation': {comp!r} is not one of {list(COMPENSATIONS)} "
                         "(a flight of a tsquad older than the field, or formation nodes set differently)")
    links = [v for h, v in net["link"].items() if h.startswith("quad") and h != "quad0"] or list(net["link"].values())
    worst = max(links, key=lambda v: (v.get("delay_ms", 0.0), v.get("loss", 0.0)))
    rad = m.get("radial_error_rms_m")
    return {"case": m.get("scenario"), "compensation": comp, "delay_ms": float(worst.get("delay_ms", 0.0)),
            "jitter_ms": float(worst.get("jitter_ms", 0.0)), "loss": float(worst.get("loss", 0.0)),
            "radial_rms_cm": None if rad is None else 100.0 * float(rad),
            "min_separation_m": m.get("min_separation_m"), "source": str(path)}


def delay_margin_summary(ops: str = "original", delays_ms=DEFAULT_DELAYS_MS, cases=SWEEP_CASES,
                         timeout_s: float = SWEEP_TIMEOUT_S) -> dict:
    """What ``bench/delay_margin.py`` prints (the offline half of ``bench/network.py``):
    ``delay_margin_ms`` {none, predict} (jitter 20 ms, loss 10 %, over ``cases``) and
    ``radial_rms_cm`` {nominal: undelayed, delay150_loss10: 150 ± 20 ms and 10 % loss with
    ``predict``, delay150_loss10_none: the same as printed} — each the worst case."""
    rows = sweep_rows(cases, delays_ms, 20.0, 0.1, COMPENSATIONS, ops, timeout_s)
    at150 = [_row(c, mode, 150.0, 0, offline_comm_metrics(
        c, graph_comm_settings(0.15, 0.02, 0.1, mode, 0, timeout_s=timeout_s), ops)) for c in cases
        for mode in COMPENSATIONS]
    nominal = max(100.0 * offline_comm_metrics(c, None, ops)["radial_error_rms_m"] for c in cases)
    worst = {mode: max(r["radial_rms_cm"] for r in at150 if r["compensation"] == mode) for mode in COMPENSATIONS}
    return {"delay_margin_ms": margins(rows)["delay_margin_ms"],
            "radial_rms_cm": {"nominal": round(nominal, 3), "delay150_loss10": round(worst["predict"], 3),
                              "delay150_loss10_none": round(worst["none"], 3)}}

