"""Compiled closed-loop step (numba): PDC–LQR (eq. 4.5) + saturation + RK4 of eq. 3.2.

The same equations as ``tsquad_controller.pdc`` and ``tsquad_dynamics.model``: ``pdc_one``
(memberships and the blended local feedback of one vehicle, eq. 4.5, inlined; the sweep
kernel uses it too) and ``step_fleet`` (one loop over the vehicles: ``pdc_one``, the rotor
saturation, one RK4 step of ``tsquad_dynamics.compiled.deriv``). ``ClosedLoop`` and the fleet
loop of ``tsquad_formation`` call it; ``AVAILABLE`` is False when numba is not installed.
``pdci_one`` / ``step_fleet_i`` are the same with integral action (``pdc_integral``, docs/integral.md):
``pdc_one`` on the limited error plus the blended integral feedback and the integrator update.
"""
from __future__ import annotations

import math

import numpy as np

from tsquad_dynamics.compiled import AVAILABLE, pack_params
from tsquad_dynamics.params import QuadParams

__all__ = [
    "pack", "step", "ZERO_FORCE", "OneVehiclePDC", "pack_integral", "NO_INTEGRAL", "OneVehiclePDCI"
]


if AVAILABLE:  # numba is optional: without it ClosedLoop uses the numpy reference path
    import numba

    from tsquad_dynamics.compiled import deriv, ground_row, rk4_held, sincos_near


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


def pack_integral(ctrl) -> tuple:
    """(ic, Kq) of a ``pdc_integral.PDCIController`` for ``pdci_one``: ic = [Δt, p_max, b, d, ω_max²,
    q̇_max (4), q_max (4), zone] (design parameters: the law's own saturation test), Kq (4, 4M) with
    Kq[j, 4 i + k] = K_q,i[k, j] (docs/integral.md eq. I3–I5)."""
    p = ctrl.p
    ic = np.concatenate(([ctrl.dt, ctrl.error_limit, p.b, p.d, p.omega_max ** 2], ctrl.input_limit, ctrl.limit,
                         [ctrl.zone]))
    return np.ascontiguousarray(ic, dtype=float), np.ascontiguousarray(ctrl.K_int_stack, dtype=float)


#: the "no integral action" constants and states of ``step_fleet_i``'s arguments (the PDC's fleet consts)
NO_INTEGRAL = (np.zeros(14), np.zeros((4, 0)), np.zeros((0, 8)))


def step(x, x_ref, dt, disturbance, consts, out, integral=None):
    """Advance (N, 12) states by dt; see ``ClosedLoop.step``. ``integral``: (ic, Kq, state (N, 8))
    of the law with integral action (``pack_integral``; state advanced in place), None for eq. 4.5."""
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
    if integral is None:
        step_fleet(x, x_ref, float(dt), dist, has_dist, *consts, out)
    else:
        step_fleet_i(x, x_ref, float(dt), dist, has_dist, *consts, *integral, out)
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
class OneVehiclePDCI(OneVehiclePDC):
    """The law with integral action for one vehicle through the compiled ``pdci_one``: ``__call__(x,
    x_ref)`` -> u (4,) as ``PDCIController.control`` on (1, 12) arrays (equal to 1e-12), advancing the
    controller's integral states (``ctrl.state`` row 0, shared with its numpy path)."""

    def __init__(self, ctrl):
        super().__init__(ctrl)
        self.owner = ctrl
        self.ic, self.Kq = pack_integral(ctrl)
        self._rl = np.empty(12)

    def __call__(self, x, x_ref) -> np.ndarray:
        out = np.empty(4)
        qv = self.owner._states(1)[0]
        pdci_step(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(x_ref, dtype=float), self.ctrl,
                  self.Kst, self.centres, self.hiv, self.ic, self.Kq, qv, self._e, self._lw, self._g, self._rl, out)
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

    @_inline
    def allocate(u1, u2, u3, u4, b, d, wmax2):
        """The rotor saturation: eq. 3.3 inverted, each ωᵢ² clipped to [0, ω_max²], eq. 3.3 again ->
        (u1, u2, u3, u4 applied, Ω_r of the clipped speeds)."""
        S, A_, C_, Y_ = u1 / b, u2 / b, u3 / b, u4 / d
        odd, even = 0.5 * (S + Y_), 0.5 * (S - Y_)
        w1 = min(max(0.5 * (odd - C_), 0.0), wmax2)
        w2 = min(max(0.5 * (even - A_), 0.0), wmax2)
        w3 = min(max(0.5 * (odd + C_), 0.0), wmax2)
        w4 = min(max(0.5 * (even + A_), 0.0), wmax2)
        om = math.sqrt(w1) - math.sqrt(w2) + math.sqrt(w3) - math.sqrt(w4)
        return b * (w1 + w2 + w3 + w4), b * (w4 - w2), b * (w3 - w1), d * (w1 - w2 + w3 - w4), om

    @_inline
    def saturates(u1, u2, u3, u4, b, d, wmax2):
        """True if a rotor speed of the command (eq. 3.3 inverted with b, d) leaves [0, ω_max²]."""
        S, A_, C_, Y_ = u1 / b, u2 / b, u3 / b, u4 / d
        odd, even = 0.5 * (S + Y_), 0.5 * (S - Y_)
        w1, w2, w3, w4 = 0.5 * (odd - C_), 0.5 * (even - A_), 0.5 * (odd + C_), 0.5 * (even + A_)
        return (min(min(w1, w2), min(w3, w4)) < 0.0) or (max(max(w1, w2), max(w3, w4)) > wmax2)

    @_inline
    def limit_reference(xv, rv, pmax, rl):
        """rl (12,) = rv with its position moved towards xv so that the position error is at most
        p_max long (docs/integral.md eq. I4); rl is rv where it already is. Returns ‖p − p_ref‖, m."""
        for j in range(12):
            rl[j] = rv[j]
        ex, ey, ez = xv[6] - rv[6], xv[8] - rv[8], xv[10] - rv[10]
        n = math.sqrt(ex * ex + ey * ey + ez * ez)
        if n > pmax:
            sc = pmax / n
            rl[6] = xv[6] - sc * ex
            rl[8] = xv[8] - sc * ey
            rl[10] = xv[10] - sc * ez
        return n

    @_inline
    def integral_feedback(qv, lw, cp0, sp0, ctrl, Kq):
        """Σ μ_i K_q,i q̃_i (4 values) with the memberships ``pdc_one`` left in ``lw``; q̃_i = q with
        (q_x, q_y) rotated by ψ_i − ψ when the heading frame is on (docs/integral.md)."""
        nm = lw.shape[0]
        total = 0.0
        for i in range(nm):
            total += lw[i]
        d0, d1, d2, d3 = 0.0, 0.0, 0.0, 0.0
        for i in range(nm):
            if lw[i] != 0.0:
                qx, qy = qv[0], qv[1]
                if ctrl[2] != 0.0:
                    cr = ctrl[3 + i] * cp0 + ctrl[3 + nm + i] * sp0      # cos(ψ_i − ψ)
                    sr = ctrl[3 + nm + i] * cp0 - ctrl[3 + i] * sp0      # sin(ψ_i − ψ)
                    qx, qy = cr * qv[0] - sr * qv[1], sr * qv[0] + cr * qv[1]
                mu = lw[i] / total
                b = 4 * i
                d0 += mu * (Kq[0, b] * qx + Kq[1, b] * qy + Kq[2, b] * qv[2] + Kq[3, b] * qv[3])
                d1 += mu * (Kq[0, b + 1] * qx + Kq[1, b + 1] * qy + Kq[2, b + 1] * qv[2] + Kq[3, b + 1] * qv[3])
                d2 += mu * (Kq[0, b + 2] * qx + Kq[1, b + 2] * qy + Kq[2, b + 2] * qv[2] + Kq[3, b + 2] * qv[3])
                d3 += mu * (Kq[0, b + 3] * qx + Kq[1, b + 3] * qy + Kq[2, b + 3] * qv[2] + Kq[3, b + 3] * qv[3])
        return d0, d1, d2, d3

    @_inline
    def integrate(qv, e, sat, ic):
        """Eq. I5 on qv (8,): q_c ← clip(q_c + Δt clip(ē_c, ±q̇_max,c), ±q_max,c) for c = x, y, z, ψ
        (ē from ``pdc_one``'s scratch ``e``), q held when ``sat``; qv[4 + c] = 1 at the clamp."""
        for c in range(4):
            j = 6 + 2 * c if c < 3 else 4
            qn = qv[c]
            if not sat:
                qn = qv[c] + ic[0] * min(max(e[j], -ic[5 + c]), ic[5 + c])
            lim = ic[9 + c]
            qv[4 + c] = 1.0 if abs(qn) >= lim else 0.0
            qv[c] = min(max(qn, -lim), lim)

    @_inline
    def pdci_one(xv, rv, cp0, sp0, cf0, ct0, ctrl, Kst, centres, hiv, ic, Kq, qv, e, lw, g, rl):
        """The law with integral action for one vehicle (``pdc_integral``, eq. I4, 4.5, I5): u from the
        integral states qv (8,), which then advance one period -> (u1, u2, u3, u4). ``rl`` (12,) scratch."""
        dist = limit_reference(xv, rv, ic[1], rl)
        u1, u2, u3, u4 = pdc_one(xv, rl, cp0, sp0, cf0, ct0, ctrl, Kst, centres, hiv, e, lw, g)
        d0, d1, d2, d3 = integral_feedback(qv, lw, cp0, sp0, ctrl, Kq)
        u1, u2, u3, u4 = u1 - d0, u2 - d1, u3 - d2, u4 - d3
        integrate(qv, e, dist > ic[13] or saturates(u1, u2, u3, u4, ic[2], ic[3], ic[4]), ic)
        return u1, u2, u3, u4

    @_jit
    def pdci_step(xv, rv, ctrl, Kst, centres, hiv, ic, Kq, qv, e, lw, g, rl, out):
        """``pdci_one`` of one vehicle -> ``out`` (4,); qv (8,) advanced in place."""
        u1, u2, u3, u4 = pdci_one(xv, rv, math.cos(xv[4]), math.sin(xv[4]), math.cos(xv[0]), math.cos(xv[2]),
                                  ctrl, Kst, centres, hiv, ic, Kq, qv, e, lw, g, rl)
        out[0], out[1], out[2], out[3] = u1, u2, u3, u4

    @_jit
    def step_fleet_i(x, x_ref, dt, dist, has_dist, pp, ctrl, Kst, centres, hiv, ic, Kq, q, out):
        """``step_fleet`` with the law with integral action (``pdci_one``): q (N, 8) the vehicles'
        integral states, advanced in place; (ic, Kq) = ``pack_integral``. RK4 by ``rk4_held``."""
        nm = centres.shape[0]
        g, e, lw, rl = np.empty(4 * nm), np.empty(12), np.empty(nm), np.empty(12)
        s, k1, k2, k3, k4 = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
        b, d, wmax2 = pp[5], pp[6], pp[14] * pp[14]
        for v in range(x.shape[0]):
            xv = x[v]
            sf0, cf0 = math.sin(xv[0]), math.cos(xv[0])
            st0, ct0 = math.sin(xv[2]), math.cos(xv[2])
            sp0, cp0 = math.sin(xv[4]), math.cos(xv[4])
            u1, u2, u3, u4 = pdci_one(xv, x_ref[v], cp0, sp0, cf0, ct0, ctrl, Kst, centres, hiv, ic, Kq, q[v],
                                      e, lw, g, rl)
            u1, u2, u3, u4, om = allocate(u1, u2, u3, u4, b, d, wmax2)
            fx, fy, fz = (dist[v, 0], dist[v, 1], dist[v, 2]) if has_dist else (0.0, 0.0, 0.0)
            rk4_held(xv, sf0, cf0, st0, ct0, sp0, cp0, u1, u2, u3, u4, om, fx, fy, fz, dt, pp, k1, k2, k3, k4, s,
                     out[v])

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
            u1, u2, u3, u4, om = allocate(u1, u2, u3, u4, b, d, wmax2)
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


if AVAILABLE:
    __all__ += ["allocate", "saturates", "limit_reference", "integral_feedback", "integrate", "pdci_one", "pdci_step",
                "step_fleet_i"]
