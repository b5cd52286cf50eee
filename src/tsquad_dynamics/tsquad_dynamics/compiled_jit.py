"""The numba-compiled pieces of eq. 3.2, re-exported by ``compiled`` when numba is installed (use
``tsquad_dynamics.compiled``'s names, not this module's)."""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "sincos_near", "deriv", "rk4_held", "held_rk4", "ground_row"
]


_jit = numba.njit(cache=True, fastmath=True, nogil=True)
#: the per-stage pieces are inlined into their callers (numba IR inlining)
_jit_inline = numba.njit(cache=True, fastmath=True, nogil=True, inline="always")


@_jit_inline
def sincos_near(a, a0, s0, c0):
    """(sin a, cos a) from those of a nearby a0 by the addition formulas.

    For |a − a0| <= 0.05 the Taylor series of sin δ, cos δ are cut after the
    δ⁹ and δ⁸ terms (remainder < 3e-20, below one ulp); farther, libm is called.
    """
    dl = a - a0
    if abs(dl) > 0.05:
        return math.sin(a), math.cos(a)
    d2 = dl * dl
    sd = dl * (1.0 + d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880)))))
    cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320))))
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@_jit_inline
def deriv(s, sf, cf, st, ct, sp, cp, u1, u2, u3, u4, om, fx, fy, fz, pp, k):
    """Eq. 3.2 at state ``s`` (12,) into ``k`` (12,), with sin/cos of φ, θ, ψ given.

    ``u1..u4`` the applied input, ``om`` the residual rotor speed Ω_r, ``fx, fy, fz``
    an external world-frame force (N).
    """
    m, l, Ix, Iy, Iz = pp[0], pp[1], pp[2], pp[3], pp[4]  # noqa: E741 (l: the thesis's arm length)
    dphi, dth, dpsi = s[1], s[3], s[5]
    k[0] = dphi
    k[1] = (dth * dpsi * (Iy - Iz) / Ix - (pp[13] / Ix) * om * dth
            - (pp[7] / Ix) * dphi * abs(dphi) + (l / Ix) * u2)
    k[2] = dth
    k[3] = (dphi * dpsi * (Iz - Ix) / Iy + (pp[13] / Iy) * om * dphi
            - (pp[8] / Iy) * dth * abs(dth) + (l / Iy) * u3)
    k[4] = dpsi
    k[5] = dphi * dth * (Ix - Iy) / Iz - (pp[9] / Iz) * dpsi * abs(dpsi) + (l / Iz) * u4
    T = u1 / m
    k[6] = s[7]
    k[7] = -(pp[10] / m) * s[7] + (cf * st * cp + sf * sp) * T + fx / m
    k[8] = s[9]
    k[9] = -(pp[11] / m) * s[9] + (cf * st * sp - sf * cp) * T + fy / m
    k[10] = s[11]
    k[11] = -(pp[12] / m) * s[11] - pp[15] + (cf * ct) * T + fz / m


@_jit_inline
def rk4_held(xv, sf0, cf0, st0, ct0, sp0, cp0, u1, u2, u3, u4, om, fx, fy, fz, dt, pp,
             k1, k2, k3, k4, s, out):
    """One RK4 step of eq. 3.2 from ``xv`` (12,) into ``out`` (12,), input held.

    sin/cos of ``xv``'s angles are passed in (the caller often has them); the
    later stages get theirs with ``sincos_near``. ``k1..k4, s`` are (12,) scratch.
    ``out`` may be ``xv``.
    """
    deriv(xv, sf0, cf0, st0, ct0, sp0, cp0, u1, u2, u3, u4, om, fx, fy, fz, pp, k1)
    for j in range(12):
        s[j] = xv[j] + 0.5 * dt * k1[j]
    sf, cf = sincos_near(s[0], xv[0], sf0, cf0)
    st, ct = sincos_near(s[2], xv[2], st0, ct0)
    sp, cp = sincos_near(s[4], xv[4], sp0, cp0)
    deriv(s, sf, cf, st, ct, sp, cp, u1, u2, u3, u4, om, fx, fy, fz, pp, k2)
    for j in range(12):
        s[j] = xv[j] + 0.5 * dt * k2[j]
    sf, cf = sincos_near(s[0], xv[0], sf0, cf0)
    st, ct = sincos_near(s[2], xv[2], st0, ct0)
    sp, cp = sincos_near(s[4], xv[4], sp0, cp0)
    deriv(s, sf, cf, st, ct, sp, cp, u1, u2, u3, u4, om, fx, fy, fz, pp, k3)
    for j in range(12):
        s[j] = xv[j] + dt * k3[j]
    sf, cf = sincos_near(s[0], xv[0], sf0, cf0)
    st, ct = sincos_near(s[2], xv[2], st0, ct0)
    sp, cp = sincos_near(s[4], xv[4], sp0, cp0)
    deriv(s, sf, cf, st, ct, sp, cp, u1, u2, u3, u4, om, fx, fy, fz, pp, k4)
    for j in range(12):
        out[j] = xv[j] + (dt / 6.0) * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])


@_jit_inline
def ground_row(out):
    """``model.ground_contact`` of one state (12,) in place: below z = 0, back to 0 with every rate zeroed."""
    if out[10] < 0.0:
        out[10] = 0.0
        out[1] = 0.0
        out[3] = 0.0
        out[5] = 0.0
        out[7] = 0.0
        out[9] = 0.0
        out[11] = 0.0


@_jit
def held_rk4(x, ua, om, force, dt, n, pp, out):
    """``n`` RK4 steps of ``dt`` from ``x`` (12,) into ``out`` (12,), with the applied input
    ``ua`` (4,), residual speed ``om`` and world-frame force ``force`` (3,) N held (ZOH;
    ``NO_FORCE`` in still air); with the ground flag ``pp[16]`` the ground constraint after each step."""
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    s = np.empty(12)
    for j in range(12):
        out[j] = x[j]
    for _ in range(n):
        rk4_held(out, math.sin(out[0]), math.cos(out[0]), math.sin(out[2]), math.cos(out[2]),
                 math.sin(out[4]), math.cos(out[4]), ua[0], ua[1], ua[2], ua[3], om,
                 force[0], force[1], force[2], dt, pp, k1, k2, k3, k4, s, out)
        if pp[16] != 0.0:
            ground_row(out)
