"""The delay-margin figure (``delay_margin.png``): radial RMS and minimum separation against the
one-way delay, both compensation modes, each case; graph measurements overlaid as points."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .delay_targets import RADIAL_LIMIT_M

__all__ = ["plot_delay_margin", "as_array"]


_COLOURS = {"x": "tab:blue", "xy": "tab:orange", "xyz": "tab:green", "sine": "tab:purple"}
_STYLES = {"none": "--", "predict": "-"}
_MARKERS = {"none": "x", "predict": "o"}


def plot_delay_margin(rows, path, graph_points=None) -> Path:
    """Write the figure to ``path``; returns it.

    ``rows``: ``delay_sweep.sweep_rows`` (the offline curves). ``graph_points``: optional measured
    points, dicts with ``case``, ``compensation``, ``delay_ms``, ``radial_rms_cm``,
    ``min_separation_m`` (e.g. from ``tsquad launch`` metrics.json), drawn as markers."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({r["case"] for r in rows}, key=lambda c: list(_COLOURS).index(c) if c in _COLOURS else 99)
    modes = [m for m in ("none", "predict") if any(r["compensation"] == m for r in rows)]
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.8))
    for c in cases:
        for mode in modes:
            col, ls = _COLOURS.get(c, "k"), _STYLES[mode]
            d, rad = as_array(rows, c, mode, "radial_rms_cm")
            ax[0].plot(d, rad, ls, color=col, label=f"{c}, {mode}")
            d, sep = as_array(rows, c, mode, "min_separation_m")
            ax[1].plot(d, sep, ls, color=col, label=f"{c}, {mode}")
    ax[0].axhline(100 * RADIAL_LIMIT_M, color="k", lw=0.8, ls=":", label="target 5 cm")
    lim = min(r["separation_limit_m"] for r in rows)
    ax[1].axhline(lim, color="k", lw=0.8, ls=":", label=f"0.5·min(R, d) = {lim:.2f} m")
    labelled = set()
    for p in graph_points or ():
        col, mk = _COLOURS.get(p.get("case"), "k"), _MARKERS.get(p.get("compensation"), "s")
        kind = f"graph {p.get('case')}, {p.get('compensation')}"
        lbl = None if kind in labelled else kind            # one legend entry per kind of marker
        labelled.add(kind)
        if p.get("radial_rms_cm") is not None:
            ax[0].plot(p["delay_ms"], p["radial_rms_cm"], mk, color=col, ms=8, mfc="none", label=lbl)
        if p.get("min_separation_m") is not None:
            ax[1].plot(p["delay_ms"], p["min_separation_m"], mk, color=col, ms=8, mfc="none", label=lbl)
    ax[0].set_yscale("log")
    ax[0].set_ylabel("radial RMS, t ≥ 5 s [cm]")
    ax[1].set_ylabel("minimum separation [m]")
    for a in ax:
        a.set_xlabel("one-way delay [ms] (jitter ±20 ms, 10 % loss per message and link)")
        a.grid(True, which="both", alpha=0.4)
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].legend(fontsize=7, ncol=2)
    ax[0].set_title("offline (lines: dashed as printed, solid predict); graph: markers")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def as_array(rows, case: str, mode: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(delays ms, values) of one case and mode, worst seed per delay (largest radial RMS,
    smallest separation)."""
    sel = [r for r in rows if r["case"] == case and r["compensation"] == mode]
    ds = np.array(sorted({r["delay_ms"] for r in sel}))
    pick = min if key == "min_separation_m" else max
    vals = np.array([pick(r[key] for r in sel if r["delay_ms"] == d) for d in ds], dtype=float)
    return ds, vals
