"""Figures of the single-vehicle experiments (thesis Fig. 3.5-3.9 and 4.3-4.18), PNG via Agg."""
from __future__ import annotations

from pathlib import Path

import matplotlib

__all__ = ["plot_states", "plot_path_3d", "plot_memberships", "plot_inputs"]


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tsquad_dynamics.model import STATE_NAMES, STATE_UNITS  # noqa: E402
from tsquad_dynamics.ts_model import memberships  # noqa: E402

_LABEL = {"phi": "φ", "dphi": "φ̇", "theta": "θ", "dtheta": "θ̇", "psi": "ψ", "dpsi": "ψ̇",
          "x": "x", "dx": "ẋ", "y": "y", "dy": "ẏ", "z": "z", "dz": "ż"}


def plot_states(path: Path, t: np.ndarray, series: dict[str, np.ndarray], title: str) -> Path:
    """12 panels, one per state; ``series`` maps a legend label to (T, 12)."""
    fig, axes = plt.subplots(4, 3, figsize=(13, 10), sharex=True)
    for k, ax in enumerate(axes.T.ravel()):
        for label, xs in series.items():
            ls = "--" if "ref" in label or "T-S" in label else "-"
            ax.plot(t, xs[:, k], ls, label=label, lw=1.2)
        ax.set_ylabel(f"{_LABEL[STATE_NAMES[k]]} [{STATE_UNITS[k]}]")
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_path_3d(path: Path, series: dict[str, np.ndarray], title: str) -> Path:
    """3-D position path; ``series`` maps a label to (T, 3) positions in m."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for label, p in series.items():
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "--" if "ref" in label else "-", label=label)
        ax.scatter(*p[0], marker="o", s=15)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_memberships(path: Path, centres: np.ndarray, sigmas: np.ndarray, title: str) -> Path:
    """Normalised memberships μ_i along each decision variable, the others at 0 (Fig. 3.5/3.8)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    span = {0: 0.8, 1: 0.8, 2: 1.6}
    for j, name in enumerate(("φ", "θ", "ψ")):
        g = np.linspace(-span[j], span[j], 400)
        xi = np.zeros((g.size, 3))
        xi[:, j] = g
        mu = memberships(xi, centres, sigmas)
        for i in range(mu.shape[1]):
            axes[j].plot(g, mu[:, i], label=f"model {i + 1}")
        axes[j].set_xlabel(f"{name} [rad] (other decision variables 0)")
        axes[j].set_ylabel("μ_i")
        axes[j].grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_inputs(path: Path, t: np.ndarray, omega: np.ndarray, title: str) -> Path:
    """Rotor-speed PRBS inputs (Fig. 3.6); ``omega`` (T, 4) rad/s."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 7), sharex=True)
    for i, ax in enumerate(axes):
        ax.step(t, omega[:, i], where="post", lw=0.8)
        ax.set_ylabel(f"ω{i + 1} [rad/s]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
