"""Compiled batch of robustness cases (numba): every vehicle one case, the whole flight in one call.

Per vehicle v and physics step k (Δt s), with everything per case:

1. odometry  x_m = x + β_v + n_v[k // noise_sub]              (``uncertainty.OdometryNoise``)
2. control   u = PDC–LQR (eq. 4.5, ``kernel.pdc_one``; one model = ``lqr_hover``), the PDC with
   integral action (``kernel.pdci_one``, docs/integral.md) or the cascaded PID
   (``baselines.PIDController``) on x_m; the integrators are per vehicle
3. allocation ω²_cmd = eq. 3.3⁻¹(u) with the *design* b, d, clipped to [0, ω_max²]
4. delay     ω²_del[k] = ω²_cmd[k − D_v] (ring buffer; the first command before that)
5. motor lag ω²[k] = a_v ω²[k−1] + (1 − a_v) ω²_del[k] (ω²[−1] = ω²_del[0])
6. plant     u_applied = eq. 3.3(ω²) with the *plant's* b, d; Ω_r from ω; RK4 of eq. 3.2
   (``tsquad_dynamics.compiled.deriv``) with the vehicle's own parameters ``pp[v]`` — their
   Kft are the wind-drag K_w — and the world force K_w ⊙ v_w[k // wind_sub] held over the step.
7. metrics   online, at every sample (``METRICS`` columns), so no trajectory is stored.

``step_fleet`` (the ClosedLoop / formation kernel) is untouched: this is a separate function.
``simulate_reference`` is the same computation in numpy (``model.derivatives`` + ``rk4_step`` +
the controllers' ``control``), the test oracle.
"""
from __future__ import annotations

import math

import numpy as np

from tsquad_dynamics.compiled import AVAILABLE
from tsquad_dynamics.integrate import rk4_step
from tsquad_dynamics.model import PSI, derivatives, inputs_from_speeds_sq, rotor_speeds_sq, wrap_angle

__all__ = ["METRICS", "SETTINGS", "settle_from_last_out", "simulate_reference", "reference_metrics"]


#: columns of the metrics array written by ``run_batch`` (sample indices are k = 0..n_steps)
METRICS = ("last_out_band", "last_out_10cm", "last_out_x", "last_out_y", "last_out_z", "last_out_psi",
           "min_cos_tilt", "sum_e2", "n_e2", "max_e_after", "diverged_step", "final_e")
#: entries of the metric settings array
SETTINGS = ("band_m", "after_step", "band2_m", "tol_x", "tol_y", "tol_z", "tol_psi", "rms_from_step")

if AVAILABLE:
    import numba

    from tsquad_dynamics.compiled import rk4_held, sincos_near

    from .kernel import _wrap
    from .kernel import pdc_one as _pdc
    from .kernel import pdci_one as _pdci

    _jit = numba.njit(cache=True, fastmath=True, nogil=True)
    _inline = numba.njit(cache=True, fastmath=True, nogil=True, inline="always")

    @_inline
    def _pid(xm, rv, c, st, dt, cf, ct, sp, cp):
        """The cascaded PID of ``baselines.PIDController`` for one vehicle; st (6,) integrators."""
        m, g, min_cos = c[0], c[1], c[5]
        # position P -> velocity set-point (limited)
        vx = rv[7] + c[6] * (rv[6] - xm[6])
        vy = rv[9] + c[7] * (rv[8] - xm[8])
        vz = rv[11] + c[8] * (rv[10] - xm[10])
        h = math.sqrt(vx * vx + vy * vy)
        if h > c[24]:
            vx *= c[24] / h
            vy *= c[24] / h
        vz = min(max(vz, -c[25]), c[25])
        ex = vx - xm[7]
        ey = vy - xm[9]
        ez = vz - xm[11]
        imv = c[27]     # clamp of the integral term K_i ∫ e_v, m/s²
        l0 = imv / max(c[12], 1e-12)
        l1 = imv / max(c[13], 1e-12)
        l2 = imv / max(c[14], 1e-12)
        st[0] = min(max(st[0] + ex * dt, -l0), l0)
        st[1] = min(max(st[1] + ey * dt, -l1), l1)
        st[2] = min(max(st[2] + ez * dt, -l2), l2)
        ax = c[9] * ex + c[12] * st[0]
        ay = c[10] * ey + c[13] * st[1]
        az = c[11] * ez + c[14] * st[2]
        ah = math.sqrt(ax * ax + ay * ay)
        amax = g * c[26]
        if ah > amax:
            ax *= amax / ah
            ay *= amax / ah
        af = ax * cp + ay * sp
        al = -ax * sp + ay * cp
        gz = max(g + az, 0.1 * g)
        th_d = math.atan2(af, gz)
        ph_d = math.atan2(-al * math.cos(th_d), gz)
        cc = max(cf * ct, min_cos)
        u1 = m * gz / cc
        rp = c[15] * (ph_d - xm[0])
        rt = c[16] * (th_d - xm[2])
        ry = c[17] * _wrap(rv[4] - xm[4]) + rv[5]
        e0 = rp - xm[1]
        e1 = rt - xm[3]
        e2 = ry - xm[5]
        imr = c[28]
        st[3] = min(max(st[3] + e0 * dt, -imr), imr)
        st[4] = min(max(st[4] + e1 * dt, -imr), imr)
        st[5] = min(max(st[5] + e2 * dt, -imr), imr)
        u2 = (c[18] * e0 + c[21] * st[3]) * c[2]
        u3 = (c[19] * e1 + c[22] * st[4]) * c[3]
        u4 = (c[20] * e2 + c[23] * st[5]) * c[4]
        return u1, u2, u3, u4

    @_jit
    def run_batch(x, ref, kind, pdc, pidc, pd, pp, wind, wind_sub, has_wind, noise, noise_sub, bias,
                  has_noise, lag_a, delay, dt, n_steps, mset, mout, pdci):
        """Fly every vehicle of ``x`` (N, 12) for ``n_steps`` steps of ``dt`` s; x is overwritten
        with the final states and ``mout`` (N, len(METRICS)) with the metrics.

        ref (R, 12): reference at step k is ref[min(k, R−1)]. kind 0 = PDC (``pdc`` =
        ``kernel.pack(...)``), 1 = PID (``pidc`` = ``baselines.pid_constants``), 2 = PDC with integral
        action (``pdc`` of its state gains, ``pdci`` = ``kernel.pack_integral``). pd (16,) design
        parameters (allocation), pp (N, 16) plant parameters. wind (N, Sw, 3) m/s (K_w = pp[v,
        10:13]); noise (N, Sn, 12), bias (N, 12); lag_a (N,), delay (N,) int64 steps; mset
        (len(SETTINGS),) metric settings.
        """
        N = x.shape[0]
        R = ref.shape[0]
        ppc, ctrl, Kst, centres, hiv = pdc
        nm = centres.shape[0]
        g = np.empty(4 * nm)
        e = np.empty(12)
        lw = np.empty(nm)
        s = np.empty(12)
        k1 = np.empty(12)
        k2 = np.empty(12)
        k3 = np.empty(12)
        k4 = np.empty(12)
        xm = np.empty(12)
        rl = np.empty(12)
        st = np.empty(8)
        ic, Kq = pdci
        dmax = 0
        for v in range(N):
            dmax = max(dmax, delay[v])
        buf = np.empty((dmax + 1, 4))
        w2l = np.empty(4)
        bd, dd = pd[5], pd[6]
        band, after, band2 = mset[0], int(mset[1]), mset[2]
        tol = mset[3:7]
        rms_from = int(mset[7])
        for v in range(N):
            xv = x[v]
            pv = pp[v]
            wmax2 = pv[14] * pv[14]
            bp, dp = pv[5], pv[6]
            Kx, Ky, Kz = pv[10], pv[11], pv[12]
            a = lag_a[v]
            D = delay[v]
            nb = D + 1
            for j in range(8):
                st[j] = 0.0
            lo_band = -1.0
            lo_b2 = -1.0
            lo_x = -1.0
            lo_y = -1.0
            lo_z = -1.0
            lo_p = -1.0
            min_c = 1.0
            se2 = 0.0
            ne2 = 0.0
            emax = 0.0
            div = -1.0
            efin = 0.0
            for k in range(n_steps + 1):
                rv = ref[min(k, R - 1)]
                # metrics of sample k (the state after k steps)
                ex = xv[6] - rv[6]
                ey = xv[8] - rv[8]
                ez = xv[10] - rv[10]
                en = math.sqrt(ex * ex + ey * ey + ez * ez)
                if not math.isfinite(en) or not math.isfinite(xv[0] + xv[2] + xv[4] + xv[1] + xv[3] + xv[5]):
                    div = k
                    break
                efin = en
                if en > band:
                    lo_band = k
                if en > band2:
                    lo_b2 = k
                if tol[0] >= 0 and abs(ex) > tol[0]:
                    lo_x = k
                if tol[1] >= 0 and abs(ey) > tol[1]:
                    lo_y = k
                if tol[2] >= 0 and abs(ez) > tol[2]:
                    lo_z = k
                if tol[3] >= 0 and abs(_wrap(xv[4] - rv[4])) > tol[3]:
                    lo_p = k
                if k >= rms_from:
                    se2 += en * en
                    ne2 += 1.0
                if k >= after and en > emax:
                    emax = en
                sf0, cf0 = math.sin(xv[0]), math.cos(xv[0])
                st0, ct0 = math.sin(xv[2]), math.cos(xv[2])
                sp0, cp0 = math.sin(xv[4]), math.cos(xv[4])
                cc = cf0 * ct0
                if cc < min_c:
                    min_c = cc
                if k == n_steps:
                    break
                # 1. odometry
                if has_noise:
                    sn = k // noise_sub
                    for j in range(12):
                        xm[j] = xv[j] + bias[v, j] + noise[v, sn, j]
                    msf, mcf = sincos_near(xm[0], xv[0], sf0, cf0)      # noise is small: addition formulas
                    mst, mct = sincos_near(xm[2], xv[2], st0, ct0)
                    msp, mcp = sincos_near(xm[4], xv[4], sp0, cp0)
                else:
                    for j in range(12):
                        xm[j] = xv[j]
                    mcf, mct, msp, mcp = cf0, ct0, sp0, cp0
                # 2. control
                if kind == 0:
                    u1, u2, u3, u4 = _pdc(xm, rv, mcp, msp, mcf, mct, ctrl, Kst, centres, hiv, e, lw, g)
                elif kind == 2:
                    u1, u2, u3, u4 = _pdci(xm, rv, mcp, msp, mcf, mct, ctrl, Kst, centres, hiv, ic, Kq, st, e, lw, g,
                                           rl)
                else:
                    u1, u2, u3, u4 = _pid(xm, rv, pidc, st, dt, mcf, mct, msp, mcp)
                # 3. allocation on the design b, d
                S_ = u1 / bd
                A_ = u2 / bd
                C_ = u3 / bd
                Y_ = u4 / dd
                odd = 0.5 * (S_ + Y_)
                even = 0.5 * (S_ - Y_)
                c0 = min(max(0.5 * (odd - C_), 0.0), wmax2)
                c1 = min(max(0.5 * (even - A_), 0.0), wmax2)
                c2 = min(max(0.5 * (odd + C_), 0.0), wmax2)
                c3 = min(max(0.5 * (even + A_), 0.0), wmax2)
                # 4. delay
                if k == 0:
                    for q in range(nb):
                        buf[q, 0], buf[q, 1], buf[q, 2], buf[q, 3] = c0, c1, c2, c3
                else:
                    q = k % nb
                    buf[q, 0], buf[q, 1], buf[q, 2], buf[q, 3] = c0, c1, c2, c3
                q = (k - D) % nb if k >= D else 0
                # 5. motor lag
                if k == 0:
                    for j in range(4):
                        w2l[j] = buf[q, j]
                else:
                    for j in range(4):
                        w2l[j] = a * w2l[j] + (1.0 - a) * buf[q, j]
                # 6. plant
                w1, w2, w3, w4 = w2l[0], w2l[1], w2l[2], w2l[3]
                om = math.sqrt(w1) - math.sqrt(w2) + math.sqrt(w3) - math.sqrt(w4)
                if has_wind:
                    sw = k // wind_sub
                    fx = Kx * wind[v, sw, 0]
                    fy = Ky * wind[v, sw, 1]
                    fz = Kz * wind[v, sw, 2]
                else:
                    fx, fy, fz = 0.0, 0.0, 0.0
                rk4_held(xv, sf0, cf0, st0, ct0, sp0, cp0, bp * (w1 + w2 + w3 + w4), bp * (w4 - w2),
                         bp * (w3 - w1), dp * (w1 - w2 + w3 - w4), om, fx, fy, fz, dt, pv,
                         k1, k2, k3, k4, s, xv)
            o = mout[v]
            o[0], o[1], o[2], o[3], o[4], o[5] = lo_band, lo_b2, lo_x, lo_y, lo_z, lo_p
            o[6], o[7], o[8], o[9], o[10], o[11] = min_c, se2, ne2, emax, div, efin


def settle_from_last_out(last_out: np.ndarray, n_steps: int, dt: float) -> np.ndarray:
    """Settling time (s) from the last sample index outside a band: 0 if never outside, inf
    if outside at the end (or diverged: pass n_steps), else (last + 1)·Δt — as
    ``metrics.settling_time``."""
    lo = np.asarray(last_out, float)
    out = (lo + 1.0) * dt
    out = np.where(lo < 0, 0.0, out)
    return np.where(lo >= n_steps, np.inf, out)


def simulate_reference(controller, design, plant, x0, ref, dt, n_steps, wind=None, wind_sub=1, noise=None,
                       noise_sub=1, bias=None, lag_a=0.0, delay=0):
    """One case in numpy, the same steps as ``run_batch`` (the test oracle): the trajectory (n_steps+1, 12).

    ``controller.control`` is called on the measured state; ``design``/``plant`` QuadParams
    (plant's Kft = K_w); ``wind`` (Sw, 3), ``noise`` (Sn, 12), ``bias`` (12,).
    """
    x = np.array(x0, float)
    traj = np.empty((n_steps + 1, 12))
    traj[0] = x
    K_w = np.array([plant.Kftx, plant.Kfty, plant.Kftz])
    hist = []
    w2l = None
    R = ref.shape[0]
    for k in range(n_steps):
        rv = ref[min(k, R - 1)]
        xm = x.copy()
        if noise is not None:
            xm += bias + noise[k // noise_sub]
        u = controller.control(xm[None], rv[None])[0]
        w2c = np.clip(rotor_speeds_sq(u, design), 0.0, plant.omega_max ** 2)
        hist.append(w2c)
        w2d = hist[k - delay] if k >= delay else hist[0]
        w2l = w2d.copy() if w2l is None else lag_a * w2l + (1.0 - lag_a) * w2d
        ua = inputs_from_speeds_sq(w2l, plant)
        w = np.sqrt(w2l)
        om = w[0] - w[1] + w[2] - w[3]
        dist = None if wind is None else K_w * wind[k // wind_sub]
        x = rk4_step(lambda s: derivatives(s, ua, om, plant, dist), x, dt)
        traj[k + 1] = x
        if not np.all(np.isfinite(x)):
            traj[k + 1:] = np.nan
            break
    return traj


def reference_metrics(traj, ref, dt, mset) -> dict:
    """``run_batch``'s metrics from a stored trajectory (for the oracle comparison)."""
    T = traj.shape[0]
    r = ref[np.minimum(np.arange(T), ref.shape[0] - 1)]
    err = traj[:, [6, 8, 10]] - r[:, [6, 8, 10]]
    en = np.linalg.norm(err, axis=1)
    ok = np.isfinite(en)
    def last(mask):
        idx = np.flatnonzero(mask & ok)
        return float(idx[-1]) if idx.size else -1.0
    band, after, band2 = mset[0], int(mset[1]), mset[2]
    out = {"last_out_band": last(en > band), "last_out_10cm": last(en > band2),
           "min_cos_tilt": float(np.nanmin(np.cos(traj[:, 0]) * np.cos(traj[:, 2]))),
           "max_e_after": float(np.nanmax(en[after:])) if after < T else 0.0,
           "diverged_step": -1.0 if ok.all() else float(np.flatnonzero(~ok)[0])}
    for name, col, tol in (("last_out_x", 0, mset[3]), ("last_out_y", 1, mset[4]), ("last_out_z", 2, mset[5])):
        out[name] = last(np.abs(err[:, col]) > tol) if tol >= 0 else -1.0
    out["last_out_psi"] = last(np.abs(wrap_angle(traj[:, PSI] - r[:, PSI])) > mset[6]) if mset[6] >= 0 else -1.0
    return out


if AVAILABLE:
    __all__ += ["run_batch"]
