"""What a run of the delay sweep must hold to pass (docs/delay.md): the radial RMS below
``RADIAL_LIMIT_M`` and the minimum separation at or above ``SEPARATION_FACTOR``·min(R, d).
Shared by the sweep (``delay_sweep``) and its figure (``delay_plots``)."""
from __future__ import annotations

__all__ = ["RADIAL_LIMIT_M", "SEPARATION_FACTOR", "separation_limit"]

RADIAL_LIMIT_M = 0.05          # radial RMS target, m
SEPARATION_FACTOR = 0.5        # min separation target, × min(R, d)


def separation_limit(sc) -> float:
    """SEPARATION_FACTOR · min(R, d), m, of scenario ``sc`` (radius R and spacing d in m)."""
    return SEPARATION_FACTOR * min(float(sc.radius), float(sc.spacing))
