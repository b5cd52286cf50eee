"""Per-model LQR gains (thesis eq. 4.8-4.12) with python-control, cached per configuration.

python-control takes ~1 s to import (it pulls in scipy.signal, scipy.stats and matplotlib),
which was most of a ``controller_node``'s start-up (issue 13). The gains depend only on
(A_i, B_i, Q, R) — the model, the operating points and the weights — so ``lqr_gains``
stores each design in a cache file named by the SHA-256 of those arrays and later loads it
without importing python-control, after checking that the cached P_i solve the ARE of
*these* matrices and K_i = R⁻¹ B_iᵀ P_i (``gains_solve_are``); a file that fails the check
is designed afresh and rewritten. Cache directory: ``$TSQUAD_CACHE_DIR`` (``off`` disables
it), else ``$XDG_CACHE_HOME/tsquad``, else ``~/.cache/tsquad``; the files live in ``lqr/``.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "CACHE_VERSION", "cache_dir", "design_key", "gains_solve_are", "lqr_gains", "closed_loop_max_real_eig",
    "lqr_unsolvable_reason"
]


#: bump when the design or the file layout changes (old files are then never read)
CACHE_VERSION = b"tsquad-lqr-1"


def cache_dir() -> Path | None:
    """Where designed gains are kept (module doc).

    Returns
    -------
    Path or None
        ``$TSQUAD_CACHE_DIR/lqr``, else ``$XDG_CACHE_HOME/tsquad/lqr``, else ``~/.cache/tsquad/lqr``;
        None when ``TSQUAD_CACHE_DIR=off``.
    """
    env = os.environ.get("TSQUAD_CACHE_DIR", "").strip()
    if env.lower() == "off":
        return None
    if env:
        return Path(env) / "lqr"
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tsquad" / "lqr"


def design_key(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> str:
    """Cache key of one design: SHA-256 of the shapes and float64 bytes of A, B, Q, R.

    Parameters
    ----------
    A : ndarray, shape (M, n, n)
        State matrices of the local models.
    B : ndarray, shape (M, n, m)
        Input matrices.
    Q : ndarray, shape (n, n)
        State weight.
    R : ndarray, shape (m, m)
        Input weight.

    Returns
    -------
    str
        64 hex digits; equal arrays give equal keys.
    """
    h = hashlib.sha256(CACHE_VERSION)
    for a in (A, B, Q, R):
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def gains_solve_are(A, B, Q, R, K, P, rtol: float = 1e-8) -> bool:
    """Whether cached (K, P) are the LQR design of (A, B, Q, R) (eq. 4.11).

    True if every P_i solves Aᵢᵀ P + P Aᵢ − P Bᵢ R⁻¹ Bᵢᵀ P + Q = 0 and K_i = R⁻¹ Bᵢᵀ P_i, both to
    ``rtol`` relative to the size of the terms, and every A_i − B_i K_i is Hurwitz.

    Parameters
    ----------
    A : ndarray, shape (M, n, n)
        State matrices.
    B : ndarray, shape (M, n, m)
        Input matrices.
    Q : ndarray, shape (n, n)
        State weight.
    R : ndarray, shape (m, m)
        Input weight, positive definite.
    K : ndarray, shape (M, m, n)
        Gains to check.
    P : ndarray, shape (M, n, n)
        ARE solutions to check.
    rtol : float
        Relative tolerance of both residuals.

    Returns
    -------
    bool
        False also when R is singular or the arrays do not fit together.
    """
    try:
        Rinv = np.linalg.inv(R)
        for i in range(A.shape[0]):
            a, b, p, k = A[i], B[i], P[i], K[i]
            res = a.T @ p + p @ a - p @ b @ Rinv @ b.T @ p + Q
            scale = max(1.0, np.abs(a.T @ p).max(), np.abs(Q).max())
            if not np.abs(res).max() <= rtol * scale:
                return False
            if not np.abs(k - Rinv @ b.T @ p).max() <= rtol * max(1.0, np.abs(k).max()):
                return False
        return closed_loop_max_real_eig(A, B, K) < 0
    except (ValueError, np.linalg.LinAlgError):
        return False


def _design(A, B, Q, R):
    import control  # ~1 s: only when a configuration is designed for the first time
    K = np.empty((A.shape[0], B.shape[2], A.shape[1]))
    P = np.empty((A.shape[0], A.shape[1], A.shape[1]))
    for i in range(A.shape[0]):
        K[i], P[i], _ = control.lqr(A[i], B[i], Q, R)
    return K, P


def _load(path: Path, A, B, Q, R):
    try:
        with np.load(path, allow_pickle=False) as z:
            K, P = np.array(z["K"], dtype=float), np.array(z["P"], dtype=float)
    except (OSError, KeyError, ValueError, EOFError):
        return None
    if K.shape != (A.shape[0], B.shape[2], A.shape[1]) or P.shape != (A.shape[0], A.shape[1], A.shape[1]):
        return None
    return K if gains_solve_are(A, B, Q, R, K, P) else None


def _store(path: Path, K, P) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, K=K, P=P)
        os.replace(tmp, path)        # atomic: a concurrent reader sees the old file or the new one
    except OSError:
        pass                         # a read-only home only costs the design time next start


def lqr_gains(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, cache: bool = True) -> np.ndarray:
    """Local LQR gains K_i = R⁻¹ B_iᵀ P_i, P_i solving the ARE of (A_i, B_i, Q, R) (eq. 4.8-4.11).

    Designed with python-control's ``lqr``; with ``cache`` a verified earlier design of the same
    arrays is loaded instead (module doc).

    Parameters
    ----------
    A : ndarray, shape (M, n, n)
        State matrices of the local models (n = 12).
    B : ndarray, shape (M, n, m)
        Input matrices (m = 4).
    Q : ndarray, shape (n, n)
        State weight, positive semi-definite (docs/readings.md §4: diag(10, 0.5, 10, ...)).
    R : ndarray, shape (m, m)
        Input weight, positive definite.
    cache : bool
        Read and write the design cache (``cache_dir``).

    Returns
    -------
    ndarray, shape (M, m, n)
        K_i: input (N) per unit of each state.

    Raises
    ------
    ValueError
        If a closed loop A_i − B_i K_i is not Hurwitz (python-control raises its own ValueError or
        LinAlgError for weights with no stabilising solution).
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    Q, R = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
    d = cache_dir() if cache else None
    path = None if d is None else d / (design_key(A, B, Q, R) + ".npz")
    if path is not None and path.exists():
        K = _load(path, A, B, Q, R)
        if K is not None:
            return K
    K, P = _design(A, B, Q, R)
    worst = closed_loop_max_real_eig(A, B, K)
    if not worst < 0:
        raise ValueError(f"LQR closed loop not Hurwitz: max Re(eig(A_i - B_i K_i)) = {worst}")
    if path is not None:
        _store(path, K, P)
    return K


def closed_loop_max_real_eig(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> float:
    """Largest real part of the eigenvalues of every closed loop A_i − B_i K_i.

    Parameters
    ----------
    A : ndarray, shape (M, n, n)
        State matrices.
    B : ndarray, shape (M, n, m)
        Input matrices.
    K : ndarray, shape (M, m, n)
        State-feedback gains.

    Returns
    -------
    float
        max_i max Re eig(A_i − B_i K_i), 1/s; negative when every local loop is stable.
    """
    acl = A - np.einsum("mij,mjk->mik", B, K)
    return float(max(np.linalg.eigvals(a).real.max() for a in acl))


def lqr_unsolvable_reason(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> str | None:
    """Why no local LQR design (eq. 4.11) can stabilise every model with these weights, or None.

    The ARE of (A_i, B_i, Q, R) has a stabilising solution iff R > 0, Q ≥ 0, (A_i, B_i) is
    stabilisable and no mode of A_i in the closed right half plane is unobservable through
    Q^(1/2) (Popov–Belevitch–Hautus rank tests at each eigenvalue λ with Re λ ≥ 0). This costs
    one eigen-decomposition per model (milliseconds, against the ~0.2 s of the design), so a
    node can refuse bad weights at once and design the gains off its control path.

    Parameters
    ----------
    A : ndarray, shape (M, n, n)
        State matrices.
    B : ndarray, shape (M, n, m)
        Input matrices.
    Q : ndarray, shape (n, n)
        State weight.
    R : ndarray, shape (m, m)
        Input weight.

    Returns
    -------
    str or None
        The reason, naming the local model (1-based) and eigenvalue; None when the design exists.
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
