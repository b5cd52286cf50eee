"""Figures of merit of a formation flight (``metrics.json``).

All metrics use the recorded samples (``SimResult``); windows are in seconds from the
start of the run. Definitions:

- ``radial_error_rms_m``: RMS of |r_0i − R| over followers and samples with t ≥ 5 s
  (``null`` when the run has no such sample, see ``formation_metrics``).
- ``spacing_error_rms_m``: RMS of |r_ij − d| over adjacent pairs (neighbours on the
  circle, see ``adjacent_pairs``), same window.
- ``min_separation_m``: least distance between any two vehicles, leader included, whole run.
- ``leader_tracking_rms_m``: RMS of |P_0 − r_0| (leader position vs its reference), whole run.
- ``settle_time_s``: first time after which every follower stays within 10 cm of the
  circle (|r_0i − R|) and every adjacent pair within 10 cm of d, to the end of the run;
  inf (``null`` in metrics.json) if it never settles.
- ``ripple`` (m): ``tsquad_controller.metrics.ripple`` (RMS of the > 1 Hz part) of each
  follower's position error relative to its reference r_i of eq. 5.3, over the window,
  then the RMS over followers — the figure the sine experiment uses (thesis §4.4.4).
"""
from __future__ import annotations

import numpy as np

from tsquad_controller.metrics import ripple, rms

__all__ = [
    "WINDOW_START_S", "SETTLE_BAND_M", "adjacent_pairs", "min_pair_distance", "formation_errors", "settle_time",
    "formation_metrics"
]


#: start of the window of the steady-state metrics, s
WINDOW_START_S = 5.0
#: band of ``settle_time_s``, m
SETTLE_BAND_M = 0.10


def adjacent_pairs(rel: np.ndarray) -> np.ndarray:
    """Indices (S, n, 2) of each follower's successor on the circle, per sample.

    ``rel`` (S, n, 3): follower positions relative to the leader. The followers are
    projected on the best-fit plane through the leader (SVD of ``rel``) and sorted by
    angle; pair k is (follower at rank k, follower at rank k+1 mod n). n = 1 gives no
    pairs (shape (S, 0, 2)); n = 2 gives the single pair once.
    """
    S, n, _ = rel.shape
    if n < 2:
        return np.zeros((S, 0, 2), dtype=np.int64)
    if n == 2:
        return np.broadcast_to(np.array([[[0, 1]]]), (S, 1, 2)).copy()
    _, _, vt = np.linalg.svd(rel, full_matrices=False)       # (S, 3, 3), rows: principal axes
    e1, e2 = vt[:, 0, :], vt[:, 1, :]
    a = np.einsum("snk,sk->sn", rel, e1)
    b = np.einsum("snk,sk->sn", rel, e2)
    order = np.argsort(np.arctan2(b, a), axis=1, kind="stable")
    return np.stack([order, np.roll(order, -1, axis=1)], axis=2)


def min_pair_distance(pos: np.ndarray) -> float:
    """Least distance between any two rows of ``pos`` (S, N, 3) over all samples, m.

    k-d tree nearest neighbour per sample for large N (no O(N²) memory)."""
    S, N, _ = pos.shape
    if N < 2:
        return float("inf")
    if N <= 64:
        # all pairs, in chunks of samples (≤ ~4 MB of differences at a time)
        iu = np.triu_indices(N, 1)
        step = max(1, (4 << 20) // (8 * 3 * len(iu[0])))
        best = np.inf
        for s0 in range(0, S, step):
            diff = pos[s0:s0 + step, iu[0], :] - pos[s0:s0 + step, iu[1], :]
            best = float(np.minimum(best, np.sqrt(np.min(np.einsum("spk,spk->sp", diff, diff)))))
        return best
    from scipy.spatial import cKDTree

    best = np.inf
    for s in range(S):
        dd, _ = cKDTree(pos[s]).query(pos[s], k=2)
        best = min(best, float(dd[:, 1].min()))
    return best


def formation_errors(pos: np.ndarray, radius: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Radial errors (S, n) = r_0i − R and adjacent spacing errors (S, P) = r_ij − d, m."""
    rel = pos[:, 1:, :] - pos[:, :1, :]
    radial = np.linalg.norm(rel, axis=2) - radius
    pairs = adjacent_pairs(rel)
    if pairs.shape[1] == 0:
        return radial, np.zeros((pos.shape[0], 0))
    S = np.arange(pos.shape[0])[:, None]
    pi = rel[S, pairs[:, :, 0]]
    pj = rel[S, pairs[:, :, 1]]
    return radial, np.linalg.norm(pi - pj, axis=2) - d


def settle_time(t: np.ndarray, radial: np.ndarray, spacing: np.ndarray, band: float = SETTLE_BAND_M) -> float:
    """First t after which all |radial| and |spacing| stay ≤ band, s (inf if never)."""
    err = np.concatenate([np.abs(radial), np.abs(spacing)], axis=1) if spacing.size else np.abs(radial)
    bad = np.flatnonzero(err.max(axis=1) > band)
    if bad.size == 0:
        return 0.0
    if bad[-1] == len(t) - 1:
        return float("inf")
    return float(t[bad[-1] + 1])


def formation_metrics(result, window_start: float = WINDOW_START_S) -> dict:
    """The metrics dict of a ``SimResult`` (see the module docstring for definitions).

    A run with no sample at t ≥ ``window_start`` (shorter than the window start) has no
    steady-state window: the windowed metrics (radial/spacing RMS and max, ripple) are
    then ``None`` (null in metrics.json) and ``metrics_window_note`` says why; the
    whole-run metrics are still computed. ``load_scenario`` rejects such files.
    """
    sc = result.scenario
    t, pos = result.t, result.pos
    radial, spacing = formation_errors(pos, sc.radius, sc.spacing)
    w = t >= window_start
    n_w = int(np.count_nonzero(w))
    lead_err = np.linalg.norm(pos[:, 0] - result.ref_pos[:, 0], axis=1)
    fol_err = pos[:, 1:] - result.ref_pos[:, 1:]
    out = {}
    if n_w:
        ripples = [ripple(t[w], fol_err[w, i]) for i in range(sc.n)]
        out.update({
            "radial_error_rms_m": rms(radial[w]),
            "spacing_error_rms_m": rms(spacing[w]) if spacing.size else 0.0,
            "ripple": float(np.sqrt(np.mean(np.square(ripples)))) if ripples else 0.0,
            "radial_error_max_m": float(np.abs(radial[w]).max()),
            "spacing_error_max_m": float(np.abs(spacing[w]).max()) if spacing.size else 0.0,
        })
        note = None
    else:
        out.update(dict.fromkeys(("radial_error_rms_m", "spacing_error_rms_m", "ripple", "radial_error_max_m",
                                  "spacing_error_max_m")))
        last = float(t[-1]) if t.size else 0.0
        note = (f"no samples in the window t >= {window_start:g} s (run recorded up to t = {last:g} s): "
                "the windowed metrics are null")
    return {
        "radial_error_rms_m": out["radial_error_rms_m"],
        "spacing_error_rms_m": out["spacing_error_rms_m"],
        "min_separation_m": min_pair_distance(pos),
        "leader_tracking_rms_m": rms(lead_err),
        "settle_time_s": settle_time(t, radial, spacing),
        "ripple": out["ripple"],
        "radial_error_max_m": out["radial_error_max_m"],
        "spacing_error_max_m": out["spacing_error_max_m"],
        "metrics_window_start_s": float(window_start),
        "metrics_window_samples": n_w,
        "metrics_window_note": note,
        "separation_floor_m": 0.5 * min(sc.radius, sc.spacing) if sc.n > 1 else 0.5 * sc.radius,
        "followers": sc.n,
        "radius_m": sc.radius,
        "spacing_m": sc.spacing,
        "duration_s": sc.duration,
        "follower_feedforward": sc.feedforward,
        "real_time_factor": result.real_time_factor,
    }
