"""Takagi-Sugeno fuzzy model of the quadrotor (thesis eq. 3.13-3.17, docs/readings.md §3).

``ẋ = Σ_i μ_i(ξ) (A_i x + B_i u + d_i)`` with ξ = (φ, θ, ψ) and Gaussian memberships.
The local matrices come from ``tsquad_dynamics.linearize``; this module only
blends them, so it needs nothing but arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import PHI, PSI, THETA, wrap_angle

__all__ = ["XI", "decision_variables", "log_weights", "memberships", "TSModel"]


XI = [PHI, THETA, PSI]


def decision_variables(x: np.ndarray) -> np.ndarray:
    """ξ = (φ, θ, ψ) of states ``x`` (N, 12) -> (N, 3), rad, with ψ wrapped to (−π, π]
    (eq. 3.17), so that a heading of 2π weighs the models as a heading of 0 does."""
    xi = np.array(np.asarray(x, dtype=float)[..., XI])
    xi[..., 2] = wrap_angle(xi[..., 2])
    return xi


def log_weights(xi: np.ndarray, centres: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """log w_i(ξ) = −Σ_j (ξ_j − c_ij)² / (2 σ_ij²) — eq. 3.15-3.16 in log space.

    ``xi`` (N, 3) rad, ``centres``/``sigmas`` (M, 3) rad -> (N, M).
    """
    z = (np.asarray(xi, dtype=float)[..., None, :] - centres) / sigmas
    return -0.5 * np.einsum("...ij,...ij->...i", z, z)


def memberships(xi: np.ndarray, centres: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """Normalised memberships μ_i(ξ) (eq. 3.15), ``(N, 3)`` -> ``(N, M)``.

    Computed as a softmax of the log-weights, so Σ μ = 1 and 0 ≤ μ ≤ 1 hold exactly
    everywhere (eq. 3.14); far from every centre, where every w_i underflows in
    linear space, μ goes to the model of largest log-weight instead of 0/0.
    """
    lw = log_weights(xi, centres, sigmas)
    lw = lw - lw.max(axis=-1, keepdims=True)
    w = np.exp(lw)
    return w / w.sum(axis=-1, keepdims=True)


@dataclass(frozen=True)
class TSModel:
    """Blended affine local models.

    A : (M, 12, 12), B : (M, 12, 4), d : (M, 12) affine terms (eq. 3.9),
    centres, sigmas : (M, 3) membership parameters in rad.
    """

    A: np.ndarray
    B: np.ndarray
    d: np.ndarray
    centres: np.ndarray
    sigmas: np.ndarray

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """μ (N, M) at states ``x`` (N, 12)."""
        return memberships(decision_variables(x), self.centres, self.sigmas)

    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ẋ = Σ μ_i (A_i x + B_i u + d_i); ``x`` (N, 12), ``u`` (N, 4) -> (N, 12)."""
        x = np.asarray(x, dtype=float)
        mu = self.memberships(x)
        local = (np.einsum("mij,...j->...mi", self.A, x) + np.einsum("mij,...j->...mi", self.B, u)
                 + self.d)
        return np.einsum("...m,...mi->...i", mu, local)
