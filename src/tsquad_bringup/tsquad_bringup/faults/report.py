"""The launcher's fault hooks: check the faults before the flight, measure and report them after.

``prepare_faults`` (before anything starts): parse ``--fault``/``--faults``, check them against the
fleet and the hosts (exit code 2 naming the bad spec). ``fault_metrics_for`` (after the flight):
``faults``, ``restarts``, ``crashes`` for metrics.json (``faults.metrics``), plus ``faults.csv``,
``fault_errors.csv`` and ``faults.png`` (formation error over time, faults marked) in the output
directory; ``fault_table`` is what ``tsquad launch`` prints.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..graph.flight import LaunchError
from .spec import FaultSpecError, LocalHosts, check_hosts, collect_faults, validate

TABLE_COLUMNS = (("kind", "kind"), ("target", "target"), ("at_s", "at [s]"), ("detected_s", "detected [s]"),
                 ("back_s", "back [s]"), ("radial_recovered_s", "on the circle [s]"),
                 ("respaced_s", "spacing < 5 cm [s]"), ("recovered_s", "recovered [s]"),
                 ("max_radial_error_m", "max radial error [m]"), ("min_separation_m", "min separation [m]"),
                 ("altitude_loss_m", "altitude loss [m]"))


def partitions_of(specs, files) -> list[str]:
    """The ``partition`` faults as ``--partition HOST@START+LENGTH`` values: on netns hosts the
    shapers cut and heal the link at those flight times (``hosts.NetSession``), which is where a
    partition is measured (``partitions`` in metrics.json). ValueError names a bad spec."""
    try:
        faults = collect_faults(specs or (), files or ())
    except FaultSpecError as exc:
        raise ValueError(str(exc)) from None
    return [f"quad{f.vehicle}@{f.at_s:g}s+{f.duration_s:g}s" for f in faults if f.kind == "partition"]


def prepare_faults(flight, specs, files, hosts) -> None:
    """Set ``flight.faults``/``flight.hosts``; LaunchError (bad input) naming a bad fault.

    ``partition`` faults are checked against the hosts here, then flown by the hosts themselves
    (``partitions_of``); the other kinds need the lock-step clock, whose steps they land on."""
    try:
        faults = collect_faults(specs or (), files or ())
        check_hosts(faults, hosts or LocalHosts())
        faults = [f for f in faults if f.kind != "partition"]
        if faults and getattr(hosts, "wall", False):
            raise FaultSpecError(f"fault '{faults[0].spec}': kill/restart/stop faults need the lock-step clock "
                                 "(--hosts local --clock lockstep); on netns hosts only partition faults")
        if faults and flight.composition not in (None, "", "none"):
            raise FaultSpecError(f"faults need one process per node (--composition none), not "
                                 f"--composition {flight.composition}")
        nodes_of = {k: [s.name for s in flight.specs if s.namespace == f"/quad{k}"]
                    for k in range(flight.sc.n_vehicles)}
        validate(faults, nodes_of, flight.duration)
        hosts = hosts or LocalHosts()
        check_hosts(faults, hosts)
    except FaultSpecError as exc:
        raise LaunchError(str(exc)) from None
    flight.faults, flight.hosts = faults, hosts


def _events(flight) -> list[dict]:
    from tsquad_msgs_py.events import parse_events
    out, seen = [], set()
    for c in flight.children:
        if c.log_path in seen:
            continue
        seen.add(c.log_path)
        try:
            out += parse_events(c.log_path.read_text(errors="replace"), c.spec.fqn)
        except OSError:
            pass
    return sorted(out, key=lambda e: e["t_s"])


def fault_metrics_for(flight, graph, offline=None) -> dict:
    """metrics.json entries of the faults (``faults.metrics`` definitions) and their files."""
    from ..graph.metrics import load_rates, membership_config
    from . import metrics as fm
    mon, sup = flight.monitor, flight.supervisor
    t = graph.t
    present = np.stack([fm.presence(t, np.array(sorted(o), dtype=float) / 1e9) for o in mon.odom], axis=1)
    first = {}
    for a in sup.applied:
        first.setdefault(a["spec"], a["t_s"])
    faults_at = [(f, first[f.spec]) for f in flight.faults if f.spec in first]
    refs = [np.array([s for s, _ in r], dtype=float) / 1e9 for r in mon.refs]
    cfg = membership_config(flight.specs)
    rates = load_rates(specs=flight.specs)
    events = _events(flight)
    figures, series = fm.measure(faults_at, t, graph.pos, present, flight.sc.radius, flight.sc.n, cfg.on_dropout,
                                 events, refs, rates.reference_timeout_s, sup.spawned)
    gaps = fm.longest_gaps([np.array(sorted(o), dtype=float) / 1e9 for o in mon.odom])
    out_dir = Path(flight.out_dir)
    _write_csv(out_dir, figures, series)
    plot_faults(out_dir / "faults.png", series, faults_at, flight.sc.name)
    rep = sup.report()
    extra = {}
    if offline is not None and faults_at:
        # the offline twin flies no faults: it agrees with the graph up to the first one
        from dataclasses import replace as _r

        from ..graph.metrics import agreement
        cut = t < faults_at[0][1]
        if cut.any():
            a = agreement(_r(graph, t=t[cut], pos=graph.pos[cut]), offline)
            extra = {"agreement_before_faults": a["agreement"],
                     "agreement_before_faults_samples": a["agreement_samples"]}
    return {**extra, "faults": figures, "restarts": rep["restarts"], "crashes": rep["crashes"],
            "crash_details": rep["crash_details"], "fault_actions": rep["fault_actions"],
            "respawns": rep["respawns"], "fault_events": events,
            "odom_longest_gap_s": {f"/quad{k}": round(g, 3) for k, g in enumerate(gaps)},
            "fault_settings": {"on_dropout": cfg.on_dropout, "neighbour_timeout_s": cfg.neighbour_timeout_s,
                               "keep_clear_m": cfg.keep_clear_m, "keep_clear_s": cfg.keep_clear_s,
                               "leader_timeout_s": cfg.leader_timeout_s, "recovery_band_m": fm.RECOVERY_BAND_M}}


def _write_csv(out_dir: Path, figures: list[dict], series: dict) -> None:
    keys = [k for k, _ in TABLE_COLUMNS] + sorted({k for f in figures for k in f} - {k for k, _ in TABLE_COLUMNS})
    with open(out_dir / "faults.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for f in figures:
            w.writerow({k: ("" if f.get(k) is None else f.get(k)) for k in keys})
    cols = ("t_s", "radial_max_m", "spacing_max_m", "formation_error_m", "members")
    data = np.column_stack([series[c] for c in cols])
    np.savetxt(out_dir / "fault_errors.csv", data, delimiter=",", header=",".join(cols), comments="",
               fmt=["%.3f", "%.5f", "%.5f", "%.5f", "%d"])


def fault_table(metrics: dict) -> str:
    """The faults as a Markdown table (what ``tsquad launch`` prints and the README shows)."""
    rows = ["| " + " | ".join(h for _, h in TABLE_COLUMNS) + " |", "|" + "---|" * len(TABLE_COLUMNS)]
    for f in metrics.get("faults", []):
        cells = []
        for k, _ in TABLE_COLUMNS:
            v = f.get(k)
            cells.append("—" if v is None else (f"{v:.3g}" if isinstance(v, float) and k.endswith("_m") else
                                                 f"{v:.2f}" if isinstance(v, float) else str(v)))
        rows.append("| " + " | ".join(cells) + " |")
    rows.append(f"\nrestarts: {metrics.get('restarts', {})}; crashes: {metrics.get('crashes', 0)}")
    rows.append("times in s after the fault; on the circle / spacing / recovered: radial, spacing, both < 5 cm "
                "from then to the next fault (— : not within it); docs/faults.md")
    return "\n".join(rows)


def plot_faults(path: Path, series: dict, faults_at: list, name: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .metrics import RECOVERY_BAND_M
    t = series["t_s"]
    floor = 1e-4
    fig, ax = plt.subplots(2, 1, figsize=(12, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax[0].plot(t, np.maximum(series["radial_max_m"], floor), lw=1, label="largest radial error |r − R|")
    ax[0].plot(t, np.maximum(series["spacing_max_m"], floor), lw=1, label="largest spacing error |r_ij − d(m)|")
    ax[0].axhline(RECOVERY_BAND_M, color="k", ls=":", lw=1, label=f"{RECOVERY_BAND_M * 100:g} cm (recovered)")
    ax[0].set_yscale("log")
    ax[0].set_ylim(floor, None)
    ax[0].set_ylabel("error [m]")
    ax[0].set_title(f"{name}: formation errors over the followers present, faults marked")
    ax[1].step(t, series["members"], where="post", color="tab:green")
    ax[1].set_ylabel("followers present")
    ax[1].set_xlabel("t [s] (sim)")
    for f, at in faults_at:
        for a in ax:
            a.axvline(at, color="tab:red", lw=1, alpha=0.7)
            if f.duration_s:
                a.axvspan(at, at + f.duration_s, color="tab:red", alpha=0.1)
        ax[0].annotate(f.spec, (at, 1.0), xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                       va="top", ha="right", color="tab:red")
    ax[0].legend(fontsize=7, loc="upper left")
    for a in ax:
        a.grid(True, alpha=0.4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
