"""Compiled control step of a fleet on MuJoCo (numba): state, PDC–LQR, saturation, rotor speeds, passive forces.

One call per physics step before ``mj_step``: for every vehicle, its state from MuJoCo's free joint
(``tsquad_dynamics.mujoco_jit.state_row``), eq. 4.5 (``kernel.pdc_one``), motors idle where asked, the
rotor saturation (eq. 3.3 inverted, ω_i² clipped to [0, ω_max²], as ``kernel.step_fleet``), the squared
rotor speeds written as MuJoCo's controls and the generalised forces (``mujoco_jit.passive_row``) with
the Ω_r of the clipped speeds. ``ClosedLoop`` (plant ``mujoco``) calls it; the same numbers as its numpy
path (``tests/core/test_mujoco.py``). ``AVAILABLE`` is False without numba.
"""
from __future__ import annotations

import math

from .kernel import AVAILABLE

__all__: list[str] = []

if AVAILABLE:
    import numba
    import numpy as np

    from tsquad_dynamics.mujoco_jit import passive_row, state_row

    from .kernel import pdc_one

    @numba.njit(cache=True, fastmath=True, nogil=True)
    def control_step(qpos, qvel, yaw, x, x_ref, idle, pp, ctrl, Kst, centres, hiv, kft, kfa, jr, force,
                     has_force, w2, omr, qfrc):
        """Into x (N, 12) the states, w2 (N, 4) the controls, omr (N,) Ω_r, qfrc (N, 6) the passive forces.

        qpos (N, 7), qvel (N, 6): MuJoCo's; yaw (N,): the previous ψ (updated); x_ref (N, 12); idle (N,)
        bool; (pp, ctrl, Kst, centres, hiv) = ``kernel.pack``; kft, kfa (3,), jr; force (N, 3) N.
        """
        nm = centres.shape[0]
        g, e, lw = np.empty(4 * nm), np.empty(12), np.empty(nm)
        b, d, wmax2 = pp[5], pp[6], pp[14] * pp[14]
        for v in range(x.shape[0]):
            xv = x[v]
            state_row(qpos[v], qvel[v], yaw[v], xv)
            yaw[v] = xv[4]
            u1, u2, u3, u4 = pdc_one(xv, x_ref[v], math.cos(xv[4]), math.sin(xv[4]), math.cos(xv[0]),
                                     math.cos(xv[2]), ctrl, Kst, centres, hiv, e, lw, g)
            if idle[v]:
                u1, u2, u3, u4 = 0.0, 0.0, 0.0, 0.0
            S, A_, C_, Y_ = u1 / b, u2 / b, u3 / b, u4 / d
            odd, even = 0.5 * (S + Y_), 0.5 * (S - Y_)
            w2[v, 0] = min(max(0.5 * (odd - C_), 0.0), wmax2)
            w2[v, 1] = min(max(0.5 * (even - A_), 0.0), wmax2)
            w2[v, 2] = min(max(0.5 * (odd + C_), 0.0), wmax2)
            w2[v, 3] = min(max(0.5 * (even + A_), 0.0), wmax2)
            om = math.sqrt(w2[v, 0]) - math.sqrt(w2[v, 1]) + math.sqrt(w2[v, 2]) - math.sqrt(w2[v, 3])
            omr[v] = om
            if has_force:
                passive_row(qvel[v], om, kft, kfa, jr, force[v, 0], force[v, 1], force[v, 2], qfrc[v])
            else:
                passive_row(qvel[v], om, kft, kfa, jr, 0.0, 0.0, 0.0, qfrc[v])


if AVAILABLE:
    __all__ += ["control_step"]
