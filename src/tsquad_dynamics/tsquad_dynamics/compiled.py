"""Eq. 3.2 compiled with numba: the one scalar implementation behind every fast path.

``tsquad_controller.kernel`` (the fused PDC + RK4 fleet step, which writes its RK4
stages out around ``deriv``: measured 40 % faster than calling ``rk4_held``) and
``plant.HeldInputPlant`` (the held-input plant of the node graph, ``held_rk4``) both use
``deriv`` and ``sincos_near`` here, so the compiled plant is written once; tests check
both against ``model.derivatives`` + ``integrate.rk4_step``. ``AVAILABLE`` is False without numba (callers then use the
numpy functions).

Parameters travel as ``pack_params(p)``: the ``QuadParams`` fields in order
(m, l, Ix, Iy, Iz, b, d, Kfax, Kfay, Kfaz, Kftx, Kfty, Kftz, Jr, omega_max, g), then the ground flag
(1.0: ``model.ground_contact`` after every step, 0.0: no ground).
"""
from __future__ import annotations

import importlib.util

import numpy as np

from .params import QuadParams

__all__ = ["AVAILABLE", "BACKENDS", "NO_FORCE", "choose_backend", "pack_params"]


#: numba is installed (the compiled functions, defined in ``compiled_jit``, are imported at the end)
AVAILABLE = importlib.util.find_spec("numba") is not None


BACKENDS = ("auto", "numba", "numpy")
#: the external force of still air, for ``held_rk4``
NO_FORCE = np.zeros(3)


def choose_backend(requested: str = "auto", plant: str = "nonlinear") -> str:
    """The one backend selector: ``"numba"`` or ``"numpy"`` for a requested backend and plant.

    ``auto`` takes the compiled path when numba is installed and the plant is the nonlinear
    model (eq. 3.2, the only plant compiled); asking for ``numba`` where it cannot run raises
    ValueError naming why. Every fast path (the held-input plant, the closed loop, the fleet
    simulator) calls this, so they agree on which implementation runs.
    """
    if requested not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {requested!r}")
    if requested == "auto":
        return "numba" if (AVAILABLE and plant == "nonlinear") else "numpy"
    if requested == "numba" and not AVAILABLE:
        raise ValueError("backend 'numba' needs numba installed (pip install numba)")
    if requested == "numba" and plant != "nonlinear":
        raise ValueError(f"backend 'numba' runs the nonlinear plant only, not {plant!r}")
    return requested


def pack_params(p: QuadParams, ground: bool = False) -> np.ndarray:
    """(17,) float64: ``p``'s fields in declaration order, then 1.0 if the plant has the ground (else 0.0)."""
    return np.array(p.as_tuple() + (1.0 if ground else 0.0,), dtype=float)



#: the compiled functions of ``compiled_jit``, imported on first use (PEP 562 ``__getattr__``)
_JIT_NAMES = ("deriv", "ground_row", "held_rk4", "rk4_held", "sincos_near")


def __getattr__(name):
    """``compiled.held_rk4`` etc.: imports ``compiled_jit`` (numba, ~0.25 s) the first time one is
    asked for. A node's plant asks on its loader thread (``HeldInputPlant.warm_in_background``),
    so numba's import is not in the node's start-up; lock-step flights stay deterministic because
    the plant's first step waits for that thread (``HeldInputPlant.wait_warm``)."""
    if name in _JIT_NAMES and AVAILABLE:
        from . import compiled_jit
        return getattr(compiled_jit, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
