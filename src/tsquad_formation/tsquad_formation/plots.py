"""Figures of a formation flight, like the thesis's Fig. 5.3–5.29 (matplotlib, Agg backend).

- ``path_3d.png``: 3-D path of the whole group (Fig. 5.10, 5.18, 5.25, 5.26);
- ``views.png``: X-Y, Y-Z and X-Z views of the paths (Fig. 5.9, 5.27–5.29);
- ``snapshot_KK.png``: the group at each waypoint (Fig. 5.3–5.8: 3-D, X-Y, Y-Z, X-Z);
- ``errors.png``: radial and adjacent-spacing errors against time.
Large fleets draw at most ``MAX_DRAWN`` follower paths (every k-th one).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .formation_metrics import adjacent_pairs, formation_errors

__all__ = ["MAX_DRAWN", "plot_all"]


MAX_DRAWN = 60
_VIEWS = (("x", "y", 0, 1), ("y", "z", 1, 2), ("x", "z", 0, 2))


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _drawn(n: int) -> np.ndarray:
    return np.arange(1, n + 1, max(1, int(np.ceil(n / MAX_DRAWN))))


def _group(ax, P: np.ndarray, pairs: np.ndarray, dims=None) -> None:
    """Leader, followers and the polygon edges at one instant; P (N, 3)."""
    sel = (lambda a: a) if dims is None else (lambda a: a[..., list(dims)])
    Q = sel(P)
    ax.scatter(*Q[0].T, c="k", marker="*", s=90, zorder=5)
    ax.scatter(*Q[1:].T, c="tab:red", s=18, zorder=5)
    for i, j in pairs:
        ax.plot(*np.stack([Q[1 + i], Q[1 + j]]).T, c="tab:red", lw=0.8)


def _cube(ax, pos: np.ndarray) -> None:
    """Equal-span 3-D limits around every vehicle's path (pos (S, N, 3)), at least 1 m."""
    lo, hi = pos.reshape(-1, 3).min(axis=0), pos.reshape(-1, 3).max(axis=0)
    mid, half = 0.5 * (lo + hi), max(0.5, 0.5 * float((hi - lo).max()))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)


def plot_all(result, metrics: dict, out_dir: str | Path) -> list[Path]:
    """Write every figure of a flight into ``out_dir``; returns their paths.

    ``path_3d.png`` (the group's path), ``views.png`` (X-Y, Y-Z, X-Z), ``snapshot_KK.png`` (the
    group at each waypoint, Fig. 5.3–5.8) and ``errors.png`` (radial and spacing errors)."""
    plt = _plt()
    out = Path(out_dir)
    sc = result.scenario
    ctx = _Context(result, _drawn(sc.n), f"{sc.name} case, {result.ops} operating points, n = {sc.n}, "
                   f"R = {sc.radius:g} m")
    files = [_path_3d(plt, ctx, out / "path_3d.png"), _views(plt, ctx, out / "views.png")]
    times = sc.trajectory.snapshot_times()
    labels = sc.trajectory.snapshot_labels()
    for k, (ts, lab) in enumerate(zip(times, labels), start=1):
        files.append(_snapshot(plt, ctx, ts, lab, out / f"snapshot_{k:02d}.png"))
    files.append(_errors(plt, ctx, metrics, out / "errors.png"))
    return files


class _Context:
    """What every figure of one flight shares."""

    def __init__(self, result, drawn: np.ndarray, title: str):
        self.r, self.sc, self.t, self.pos = result, result.scenario, result.t, result.pos
        self.drawn, self.title = drawn, title
        P = self.pos[-1:]
        self.pairs_end = (adjacent_pairs(P[:, 1:] - P[:, :1])[0] if self.sc.n <= 200
                          else np.zeros((0, 2), int))


def _save(plt, fig, path: Path, dpi: int = 110) -> Path:
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _path_3d(plt, c: _Context, path: Path) -> Path:
    fig = plt.figure(figsize=(8, 6.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*c.r.ref_pos[:, 0].T, "k--", lw=0.8, label="leader reference")
    ax.plot(*c.pos[:, 0].T, "k", lw=1.6, label="leader")
    for i in c.drawn:
        ax.plot(*c.pos[:, i].T, lw=0.8, label=f"follower {i}" if c.sc.n <= 6 else None)
    _group(ax, c.pos[-1], c.pairs_end)
    ax.scatter(*c.pos[0, 1:].T, c="tab:gray", marker="o", s=12, label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    _cube(ax, c.pos)
    ax.set_title(f"Group path (3-D)\n{c.title}")
    ax.legend(fontsize=7, loc="upper left")
    return _save(plt, fig, path)


def _views(plt, c: _Context, path: Path) -> Path:
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.8))
    for ax, (a, b, ia, ib) in zip(axs, _VIEWS):
        ax.plot(c.r.ref_pos[:, 0, ia], c.r.ref_pos[:, 0, ib], "k--", lw=0.8, label="leader reference")
        ax.plot(c.pos[:, 0, ia], c.pos[:, 0, ib], "k", lw=1.6, label="leader")
        for i in c.drawn:
            ax.plot(c.pos[:, i, ia], c.pos[:, i, ib], lw=0.8, label=f"follower {i}" if c.sc.n <= 6 else None)
        _group(ax, c.pos[-1], c.pairs_end, dims=(ia, ib))
        ax.set_xlabel(f"{a} (m)")
        ax.set_ylabel(f"{b} (m)")
        ax.set_title(f"{a.upper()}-{b.upper()} view")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.suptitle(c.title)
    fig.tight_layout()
    return _save(plt, fig, path)


def _snapshot(plt, c: _Context, ts: float, label: str, path: Path) -> Path:
    pos, sc = c.pos, c.sc
    s = int(np.clip(np.searchsorted(c.t, ts - 1e-9), 0, len(c.t) - 1))
    P = pos[s]
    pairs = adjacent_pairs(P[None, 1:] - P[None, :1])[0] if sc.n <= 200 else np.zeros((0, 2), int)
    fig = plt.figure(figsize=(15, 4.2))
    ax = fig.add_subplot(1, 4, 1, projection="3d")
    ax.plot(*pos[: s + 1, 0].T, "k", lw=1.2)
    for i in c.drawn:
        ax.plot(*pos[: s + 1, i].T, lw=0.6)
    _group(ax, P, pairs)
    _cube(ax, pos[: s + 1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("3-D")
    for col, (a, b, ia, ib) in enumerate(_VIEWS, start=2):
        ax = fig.add_subplot(1, 4, col)
        ax.plot(pos[: s + 1, 0, ia], pos[: s + 1, 0, ib], "k", lw=1.2)
        for i in c.drawn:
            ax.plot(pos[: s + 1, i, ia], pos[: s + 1, i, ib], lw=0.6)
        _group(ax, P, pairs, dims=(ia, ib))
        ang = np.linspace(0, 2 * np.pi, 200)
        if (ia, ib) == (0, 1):
            ax.plot(P[0, 0] + sc.radius * np.cos(ang), P[0, 1] + sc.radius * np.sin(ang), ":", c="gray", lw=0.8)
        ax.set_xlabel(f"{a} (m)")
        ax.set_ylabel(f"{b} (m)")
        ax.set_title(f"{a.upper()}-{b.upper()} view")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Group when {label} (t = {c.t[s]:.1f} s) - {c.title}")
    fig.tight_layout()
    return _save(plt, fig, path, dpi=100)


def _errors(plt, c: _Context, metrics: dict, path: Path) -> Path:
    radial, spacing = formation_errors(c.pos, c.sc.radius, c.sc.spacing)
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    axs[0].plot(c.t, radial[:, c.drawn - 1] * 100, lw=0.8)
    axs[0].set_ylabel("r_0i - R (cm)")
    axs[0].set_title(f"Formation errors - {c.title}")
    if spacing.size:
        axs[1].plot(c.t, spacing[:, : min(spacing.shape[1], MAX_DRAWN)] * 100, lw=0.8)
    axs[1].set_ylabel("r_ij - d, adjacent (cm)")
    axs[1].set_xlabel("t (s)")
    win = metrics.get("metrics_window_start_s", 5.0)
    for ax in axs:
        ax.axvline(win, c="gray", ls=":", lw=0.8)
        ax.grid(alpha=0.3)
    if metrics.get("radial_error_rms_m") is None:
        note = f"no samples at t >= {win:g} s: no steady-state metrics"
    else:
        note = (f"radial RMS {metrics['radial_error_rms_m']*100:.2f} cm, spacing RMS "
                f"{metrics['spacing_error_rms_m']*100:.2f} cm (t >= {win:g} s)")
    axs[1].text(0.01, 0.92, note, transform=axs[1].transAxes, fontsize=8)
    fig.tight_layout()
    return _save(plt, fig, path)
