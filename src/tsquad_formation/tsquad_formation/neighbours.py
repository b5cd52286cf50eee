"""Who senses whom: unordered pairs of followers closer than the sensing range D.

Brute force (all pairs, O(n²)) for small fleets, a k-d tree (``scipy.spatial.cKDTree``,
O(n log n)) for large ones. The pair list feeds ``offsets.follower_offsets``; the
simulator queries with range D + skin and reuses the list until some vehicle moved
more than skin/2 (a Verlet list), so the tree is not rebuilt every step.
"""
from __future__ import annotations

import numpy as np

__all__ = ["BRUTE_FORCE_MAX", "all_pairs", "neighbour_pairs", "neighbours_of"]


#: fleets up to this many followers use all pairs (cheaper than a tree, no rebuilds)
BRUTE_FORCE_MAX = 48


def all_pairs(n: int) -> np.ndarray:
    """Every unordered pair (i, j), i < j, of n followers: ``(n(n−1)/2, 2)`` int64."""
    i, j = np.triu_indices(n, k=1)
    return np.stack([i, j], axis=1).astype(np.int64)


def neighbour_pairs(positions: np.ndarray, sensing_range: float, method: str = "auto") -> np.ndarray:
    """Pairs (i, j), i < j, of rows of ``positions`` (n, m) with |P_i − P_j| ≤ D.

    ``method``: ``"brute"``, ``"kdtree"`` or ``"auto"`` (k-d tree above ``BRUTE_FORCE_MAX``).
    Returns ``(M, 2)`` int64, sorted lexicographically (deterministic).
    """
    p = np.asarray(positions, dtype=float)
    n = p.shape[0]
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    if method == "auto":
        method = "brute" if n <= BRUTE_FORCE_MAX else "kdtree"
    if method == "brute":
        pairs = all_pairs(n)
        dist = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
        return pairs[dist <= sensing_range]
    if method == "kdtree":
        from scipy.spatial import cKDTree

        pairs = cKDTree(p).query_pairs(sensing_range, output_type="ndarray").astype(np.int64)
        if pairs.size == 0:
            return np.zeros((0, 2), dtype=np.int64)
        pairs.sort(axis=1)
        return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    raise ValueError(f"method must be auto, brute or kdtree, got {method!r}")


def neighbours_of(i: int, positions: np.ndarray, sensing_range: float, return_indices: bool = False):
    """Positions (k, m) of the followers other than ``i`` within range D of follower ``i``.

    ``return_indices=True`` also returns their row numbers (k,) — what
    ``offsets.follower_offset(..., index=i, neighbour_indices=...)`` needs for the
    tie-break of coincident followers.
    """
    p = np.asarray(positions, dtype=float)
    dist = np.linalg.norm(p - p[i], axis=1)
    mask = dist <= sensing_range
    mask[i] = False
    if return_indices:
        return p[mask], np.flatnonzero(mask)
    return p[mask]
