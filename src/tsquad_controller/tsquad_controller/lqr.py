"""Per-model LQR gains (thesis eq. 4.8-4.12) with python-control."""
from __future__ import annotations

import control
import numpy as np


def lqr_gains(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K_i = R⁻¹ B_iᵀ P_i with P_i solving the ARE of (A_i, B_i, Q, R) — eq. 4.11.

    ``A`` (M, n, n), ``B`` (M, n, m), ``Q`` (n, n), ``R`` (m, m) -> ``K`` (M, m, n).
    Raises ``ValueError`` if any closed loop A_i − B_i K_i is not Hurwitz.
    """
    K = np.empty((A.shape[0], B.shape[2], A.shape[1]))
    for i in range(A.shape[0]):
        K[i], _, _ = control.lqr(A[i], B[i], Q, R)
    worst = closed_loop_max_real_eig(A, B, K)
    if not worst < 0:
        raise ValueError(f"LQR closed loop not Hurwitz: max Re(eig(A_i - B_i K_i)) = {worst}")
    return K


def closed_loop_max_real_eig(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> float:
    """Largest real part of the eigenvalues of every A_i − B_i K_i (1/s)."""
    acl = A - np.einsum("mij,mjk->mik", B, K)
    return float(max(np.linalg.eigvals(a).real.max() for a in acl))
