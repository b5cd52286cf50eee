"""Compiled closed-loop step (numba): PDC–LQR (eq. 4.5) + saturation + RK4 of eq. 3.2.

The same equations as ``tsquad_controller.pdc`` and ``tsquad_dynamics.model``: ``pdc_one``
(memberships and the blended local feedback of one vehicle, eq. 4.5, inlined; the sweep
kernel uses it too) and ``step_fleet`` (one loop over the vehicles: ``pdc_one``, the rotor
saturation, one RK4 step of ``tsquad_dynamics.compiled.deriv``). ``ClosedLoop`` and the fleet
loop of ``tsquad_formation`` call it; ``AVAILABLE`` is False when numba is not installed.
"""
from __future__ import annotations

import math

import numpy as np

from tsquad_dynamics.compiled import AVAILABLE, pack_params
from tsquad_dynamics.params import QuadParams

__all__ = ["pack", "step", "ZERO_FORCE", "OneVehiclePDC"]


if AVAILABLE:  # numba is optional: without it ClosedLoop uses the numpy reference path
    import numba

    from tsquad_dynamics.compiled import deriv, ground_row, sincos_near


def pack(plant: QuadParams, design: QuadParams, K: np.ndarray, centres: np.ndarray,
         sigmas: np.ndarray, min_cos: float, heading_frame: bool = False, ground: bool = False) -> tuple:
    """Constants of the kernel as contiguous float64 arrays (``ground``: the plant's ground constraint)."""
    pp = pack_params(plant, ground)
    centres = np.asarray(centres, dtype=float)
    # [m g, min cos, heading-frame flag, then cos ψ_i, sin ψ_i of every model's centre]
    ctrl = np.concatenate(([design.m * design.g, min_cos, 1.0 if heading_frame else 0.0],
                           np.cos(centres[:, 2]), np.sin(centres[:, 2])))
    # K_stack[j, 4 i + k] = K_i[k, j]: one contiguous row of every local gain per state
    k_stack = np.ascontiguousarray(np.asarray(K, dtype=float).reshape(-1, 12).T)
    return (pp, ctrl, k_stack,
            np.ascontiguousarray(centres, dtype=float),
            np.ascontiguousarray(0.5 / np.asarray(sigmas, dtype=float) ** 2))


def step(x, x_ref, dt, disturbance, consts, out):
    """Advance (N, 12) states by dt; see ``ClosedLoop.step``."""
    x = np.ascontiguousarray(x, dtype=float)
    x_ref = np.ascontiguousarray(x_ref, dtype=float)
    if x_ref.shape != x.shape:
        x_ref = np.ascontiguousarray(np.broadcast_to(x_ref, x.shape))
    n = x.shape[0]
    if disturbance is None:
        dist = ZERO_FORCE
        has_dist = False
    else:
        dist = np.ascontiguousarray(np.broadcast_to(disturbance, (n, 3)), dtype=float)
        has_dist = True
    step_fleet(x, x_ref, float(dt), dist, has_dist, *consts, out)
    return out


#: the "no disturbance" force array (1, 3) for ``step_fleet``
ZERO_FORCE = np.zeros((1, 3))


class OneVehiclePDC:
    """Eq. 4.5 for one vehicle through the compiled ``pdc_one`` (issue 13: ``controller_node``'s
    per-odometry step, ~2 µs against ~75 µs for ``PDCController.control`` on (1, 12) arrays).

    ``__call__(x, x_ref)``: state and reference (12,) [docs/readings.md §1 order] -> u (4,)
    (u1 N, u2, u3 N, u4 N·m/l as eq. 3.3), the same numbers as ``PDCController.control`` to
    1e-12 (``tests/core``). Built from a ``PDCController`` (its gains, centres, dispersions,
    ``min_cos`` and heading-frame flag); needs numba (``AVAILABLE``).
    """

    def __init__(self, ctrl):
        c = ctrl
        _, self.ctrl, self.Kst, self.centres, self.hiv = pack(c.p, c.p, c.K, c.ops.centres, c.ops.sigmas,
                                                              c.cfg.min_cos, c.cfg.heading_frame)
        nm = self.centres.shape[0]
        self._e, self._lw, self._g = np.empty(12), np.empty(nm), np.empty(4 * nm)

    def __call__(self, x, x_ref) -> np.ndarray:
        out = np.empty(4)
        pdc_step(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(x_ref, dtype=float),
                 self.ctrl, self.Kst, self.centres, self.hiv, self._e, self._lw, self._g, out)
        return out
#: log of the relative weight below which a model's contribution is under one ulp
_LOG_EPS = math.log(1e-16)

if AVAILABLE:
    _jit = numba.njit(cache=True, fastmath=True, nogil=True)
    _inline = numba.njit(cache=True, fastmath=True, nogil=True, inline="always")

    @_inline
    def _wrap(a):
        """a wrapped to (-pi, pi]."""
        if not (-math.pi < a <= math.pi):
            a = math.pi - ((math.pi - a) % (2.0 * math.pi))
            if a <= -math.pi:
                a += 2.0 * math.pi
        return a

    @_inline
    def pdc_one(xv, rv, cp0, sp0, cf0, ct0, ctrl, Kst, centres, hiv, e, lw, g):
        """Eq. 4.5 for one vehicle: u = u_ff − Σ μ_i K_i (x − x_ref) -> (u1, u2, u3, u4).

        ``xv``, ``rv`` (12,) state and reference; cos/sin of its ψ, cos φ, cos θ; the packed
        constants; ``e`` (12,), ``lw`` (M,), ``g`` (4M,) scratch. Also the sweep kernel's PDC."""
        nm = centres.shape[0]
        for j in range(12):
            e[j] = xv[j] - rv[j]
        e[4] = _wrap(e[4])
        psi = _wrap(xv[4])                                   # ξ uses the wrapped yaw
        best = -1e300
        for i in range(nm):
            a0 = xv[0] - centres[i, 0]
            a1 = xv[2] - centres[i, 1]
            a2 = psi - centres[i, 2]
            lw[i] = -(a0 * a0 * hiv[i, 0] + a1 * a1 * hiv[i, 1] + a2 * a2 * hiv[i, 2])
            if lw[i] > best:
                best = lw[i]
        # memberships as a softmax of log-weights; a model whose weight is below
        # 1e-16 of the largest adds less than one rounding error and is skipped
        total = 0.0
        for i in range(nm):
            if lw[i] - best > _LOG_EPS:
                lw[i] = math.exp(lw[i] - best)
                total += lw[i]
            else:
                lw[i] = 0.0
        # every local feedback K_i e at once: g = K_stackᵀ e (contiguous, vectorises)
        nq = 4 * nm
        for q in range(nq):
            g[q] = Kst[0, q] * e[0]
        for j in range(1, 12):
            ej = e[j]
            for q in range(nq):
                g[q] += Kst[j, q] * ej
        if ctrl[2] != 0.0:
            # heading frame: K_i sees (x, ẋ, y, ẏ) errors rotated by ψ_i − ψ
            for i in range(nm):
                if lw[i] != 0.0:
                    cr = ctrl[3 + i] * cp0 + ctrl[3 + nm + i] * sp0      # cos(ψ_i − ψ)
                    sr = ctrl[3 + nm + i] * cp0 - ctrl[3 + i] * sp0      # sin(ψ_i − ψ)
                    d6 = cr * e[6] - sr * e[8] - e[6]
                    d7 = cr * e[7] - sr * e[9] - e[7]
                    d8 = sr * e[6] + cr * e[8] - e[8]
                    d9 = sr * e[7] + cr * e[9] - e[9]
                    for q in range(4 * i, 4 * i + 4):
                        g[q] += Kst[6, q] * d6 + Kst[7, q] * d7 + Kst[8, q] * d8 + Kst[9, q] * d9
        u1 = ctrl[0] / max(cf0 * ct0, ctrl[1])
        u2 = 0.0
        u3 = 0.0
        u4 = 0.0
        for i in range(nm):
            if lw[i] != 0.0:
                mu = lw[i] / total
                u1 -= mu * g[4 * i]
                u2 -= mu * g[4 * i + 1]
                u3 -= mu * g[4 * i + 2]
                u4 -= mu * g[4 * i + 3]
        return u1, u2, u3, u4

    @_jit
    def pdc_step(xv, rv, ctrl, Kst, centres, hiv, e, lw, g, out):
        """``pdc_one`` of one vehicle: state ``xv`` and reference ``rv`` (12,) -> ``out`` (4,) (eq. 4.5).
        ``e`` (12,), ``lw`` (M,), ``g`` (4M,) scratch; constants as ``pack(...)`` gives them."""
        u1, u2, u3, u4 = pdc_one(xv, rv, math.cos(xv[4]), math.sin(xv[4]), math.cos(xv[0]), math.cos(xv[2]),
                                 ctrl, Kst, centres, hiv, e, lw, g)
        out[0], out[1], out[2], out[3] = u1, u2, u3, u4

    @_jit
    def step_fleet(x, x_ref, dt, dist, has_dist, pp, ctrl, Kst, centres, hiv, out):
        """PDC–LQR (``pdc_one``, eq. 4.5) + saturation (eq. 3.3 inverted, ωᵢ² clipped to [0, ω_max²])
        + one RK4 step of eq. 3.2 with the input held, for every vehicle: x (N, 12) -> out (N, 12); with the
        ground flag ``pp[16]``, the ground constraint (``model.ground_contact``) after the step.

        ``dist`` (N, 3) world force [N] when ``has_dist``; (pp, ctrl, Kst, centres, hiv) = ``pack(...)``.
        The RK4 stages are written out around ``compiled.deriv``: calling ``compiled.rk4_held`` per
        vehicle, or splitting the step into passes over the fleet, measured 15–25 % slower.
        """
        nm = centres.shape[0]
        g, e, lw = np.empty(4 * nm), np.empty(12), np.empty(nm)
        s, k1, k2, k3, k4 = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
        b, d, wmax2 = pp[5], pp[6], pp[14] * pp[14]
        for v in range(x.shape[0]):
            xv = x[v]
            sf0, cf0 = math.sin(xv[0]), math.cos(xv[0])
            st0, ct0 = math.sin(xv[2]), math.cos(xv[2])
            sp0, cp0 = math.sin(xv[4]), math.cos(xv[4])
            u1, u2, u3, u4 = pdc_one(xv, x_ref[v], cp0, sp0, cf0, ct0, ctrl, Kst, centres, hiv, e, lw, g)
            S, A_, C_, Y_ = u1 / b, u2 / b, u3 / b, u4 / d
            odd, even = 0.5 * (S + Y_), 0.5 * (S - Y_)
            w1 = min(max(0.5 * (odd - C_), 0.0), wmax2)
            w2 = min(max(0.5 * (even - A_), 0.0), wmax2)
            w3 = min(max(0.5 * (odd + C_), 0.0), wmax2)
            w4 = min(max(0.5 * (even + A_), 0.0), wmax2)
            u1, u2, u3, u4 = b * (w1 + w2 + w3 + w4), b * (w4 - w2), b * (w3 - w1), d * (w1 - w2 + w3 - w4)
            om = math.sqrt(w1) - math.sqrt(w2) + math.sqrt(w3) - math.sqrt(w4)
            fx, fy, fz = (dist[v, 0], dist[v, 1], dist[v, 2]) if has_dist else (0.0, 0.0, 0.0)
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
                out[v, j] = xv[j] + (dt / 6.0) * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
            if pp[16] != 0.0:
                ground_row(out[v])


if AVAILABLE:
    __all__ += ["pdc_one", "pdc_step", "step_fleet"]
