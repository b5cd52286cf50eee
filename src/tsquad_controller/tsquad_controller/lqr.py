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


def lqr_unsolvable_reason(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> str | None:
    """Why no local LQR design (eq. 4.11) can stabilise every model with these weights, or None.

    The ARE of (A_i, B_i, Q, R) has a stabilising solution iff R > 0, Q ≥ 0, (A_i, B_i) is
    stabilisable and no mode of A_i in the closed right half plane is unobservable through
    Q^{1/2} (Popov–Belevitch–Hautus rank tests at each eigenvalue λ with Re λ ≥ 0). This costs
    one eigen-decomposition per model — milliseconds, against the ~0.2 s of the design — so a
    node can refuse bad weights at once and design the gains off its control path.
    ``A`` (M, n, n), ``B`` (M, n, m), ``Q`` (n, n), ``R`` (m, m).
    """
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    if not np.all(np.isfinite(Q)) or not np.all(np.isfinite(R)):
        return "Q and R must be finite"
    if np.linalg.eigvalsh(0.5 * (R + R.T)).min() <= 0:
        return "R must be positive definite"
    w, V = np.linalg.eigh(0.5 * (Q + Q.T))
    if w.min() < -1e-12 * max(1.0, abs(w).max()):
        return "Q must be positive semi-definite"
    q_half = np.sqrt(np.clip(w, 0.0, None))[:, None] * V.T
    n = A.shape[1]
    for i in range(A.shape[0]):
        scale = max(1.0, np.abs(A[i]).max())
        for lam in np.linalg.eigvals(A[i]):
            if lam.real < -1e-9 * scale:
                continue
            shifted = A[i] - lam * np.eye(n)
            tol = 1e-9 * scale
            if np.linalg.matrix_rank(np.hstack([shifted, B[i]]), tol=tol) < n:
                return f"local model {i + 1} is not stabilisable at eigenvalue {lam:.3g}"
            if np.linalg.matrix_rank(np.vstack([shifted, q_half]), tol=tol) < n:
                return (f"Q gives no weight to the mode of local model {i + 1} at eigenvalue {lam.real:.3g}: "
                        "no stabilising LQR gain")
    return None
