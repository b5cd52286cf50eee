"""The offline fleet simulations' divergence error (``fleet_sim``, ``fleet_comm``): which vehicle,
which of its arrays and at what time stopped being finite, as a ``FloatingPointError``."""
from __future__ import annotations

import numpy as np

__all__ = ["raise_diverged"]


def raise_diverged(sc, t_s: float, x: np.ndarray, vehicle: int | None = None, ref: np.ndarray | None = None,
                   off: np.ndarray | None = None) -> None:
    """Raise FloatingPointError: at time ``t_s`` (s) the state x (N, 12), the reference ref (N, 12)
    or the follower offset off (N, m) (row 0 unused) of a vehicle of scenario ``sc`` is not finite.
    ``vehicle`` None: the first vehicle with a non-finite row."""
    rows = {"state": x, "reference": ref, "formation offset": off}
    bad = {w: ~np.all(np.isfinite(a), axis=1) for w, a in rows.items() if a is not None}
    if off is not None:
        bad["formation offset"][0] = False
    if vehicle is None:
        vehicle = int(np.flatnonzero(np.any(list(bad.values()), axis=0))[0])
    what = next((w for w, b in bad.items() if b[vehicle]), "state")
    who = "the leader" if vehicle == 0 else f"follower {vehicle}"
    raise FloatingPointError(f"state diverged at t = {t_s:.3f} s: vehicle {vehicle} ({who}) has a non-finite "
                             f"{what} (scenario {sc.name!r})")
