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
    """Decision variables ξ = (φ, θ, ψ) of states, with ψ wrapped to (−π, π] (eq. 3.17).

    So a heading of 2π weighs the models as a heading of 0 does.

    Parameters
    ----------
    x : array_like, shape (N, 12)
        States (eq. 3.5), rad, rad/s, m, m/s.

    Returns
    -------
    ndarray, shape (N, 3)
        ξ, rad.
    """
    xi = np.array(np.asarray(x, dtype=float)[..., XI])
    xi[..., 2] = wrap_angle(xi[..., 2])
    return xi


def log_weights(xi: np.ndarray, centres: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """Log of the Gaussian rule weights, log w_i(ξ) = −Σ_j (ξ_j − c_ij)² / (2 σ_ij²) (eq. 3.15-3.16).

    Parameters
    ----------
    xi : array_like, shape (N, 3)
        Decision variables (φ, θ, ψ), rad.
    centres : ndarray, shape (M, 3)
        Membership centres c_ij, rad (the operating points, Table 3.2 / 3.6).
    sigmas : ndarray, shape (M, 3)
        Dispersions σ_ij, rad (Table 3.3 / 3.6).

    Returns
    -------
    ndarray, shape (N, M)
        log w_i, dimensionless.
    """
    z = (np.asarray(xi, dtype=float)[..., None, :] - centres) / sigmas
    return -0.5 * np.einsum("...ij,...ij->...i", z, z)


def memberships(xi: np.ndarray, centres: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """Normalised memberships μ_i(ξ) = w_i / Σ_k w_k (eq. 3.14-3.15).

    Computed as a softmax of the log-weights, so Σ μ = 1 and 0 ≤ μ ≤ 1 hold exactly everywhere;
    far from every centre, where every w_i underflows in linear space, μ goes to the model of
    largest log-weight instead of 0/0 (docs/readings.md §3).

    Parameters
    ----------
    xi : array_like, shape (N, 3)
        Decision variables (φ, θ, ψ), rad.
    centres : ndarray, shape (M, 3)
        Membership centres c_ij, rad.
    sigmas : ndarray, shape (M, 3)
        Dispersions σ_ij, rad.

    Returns
    -------
    ndarray, shape (N, M)
        μ, dimensionless, each row summing to 1.
    """
    lw = log_weights(xi, centres, sigmas)
    lw = lw - lw.max(axis=-1, keepdims=True)
    w = np.exp(lw)
    return w / w.sum(axis=-1, keepdims=True)


@dataclass(frozen=True)
class TSModel:
    """Blended affine local models, ẋ = Σ_i μ_i(ξ) (A_i x + B_i u + d_i) (eq. 3.13 with eq. 3.9's d_i).

    Parameters
    ----------
    A : ndarray, shape (M, 12, 12)
        State matrices of the local models (``linearize.local_models``).
    B : ndarray, shape (M, 12, 4)
        Input matrices.
    d : ndarray, shape (M, 12)
        Affine terms (eq. 3.9), in the units of ẋ.
    centres : ndarray, shape (M, 3)
        Membership centres over ξ = (φ, θ, ψ), rad.
    sigmas : ndarray, shape (M, 3)
        Membership dispersions, rad.
    """

    A: np.ndarray
    B: np.ndarray
    d: np.ndarray
    centres: np.ndarray
    sigmas: np.ndarray

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """Memberships μ at states ``x`` (eq. 3.14-3.17).

        Parameters
        ----------
        x : array_like, shape (N, 12)
            States (eq. 3.5).

        Returns
        -------
        ndarray, shape (N, M)
            μ, each row summing to 1.
        """
        return memberships(decision_variables(x), self.centres, self.sigmas)

    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The blended dynamics ẋ = Σ μ_i(ξ) (A_i x + B_i u + d_i) (eq. 3.13).

        Parameters
        ----------
        x : array_like, shape (N, 12)
            States, rad, rad/s, m, m/s (eq. 3.5).
        u : array_like, shape (N, 4)
            Inputs: thrust in N, roll, pitch and yaw inputs in N (not saturated).

        Returns
        -------
        ndarray, shape (N, 12)
            Time derivative of the states.
        """
        x = np.asarray(x, dtype=float)
        mu = self.memberships(x)
        local = (np.einsum("mij,...j->...mi", self.A, x) + np.einsum("mij,...j->...mi", self.B, u)
                 + self.d)
        return np.einsum("...m,...mi->...i", mu, local)
