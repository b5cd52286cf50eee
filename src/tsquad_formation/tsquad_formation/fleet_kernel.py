"""Compiled inner loop of the fleet simulation (numba).

Runs the 1 kHz PDC–LQR + RK4 step of ``tsquad_controller.kernel`` for the whole fleet,
the offset law (``offsets.follower_offsets``, same equations, scalar loops) every
``steps_per_update`` steps, the follower references of eq. 5.3 every step, and records
every ``record_every`` steps — all without returning to Python. It returns early when
some vehicle has moved more than ``skin/2`` since the neighbour list was built, so the
caller can rebuild it (Verlet list); ``skin = inf`` means the list (all pairs) is final.
After every step it checks the new state, and after every offset update the offsets,
for NaN/inf and, if it finds any, stops and reports the step and vehicle in ``status``
(the caller raises FloatingPointError), so a NaN never reaches the controller kernel
(the caller checks the initial state and the leader's reference beforehand).
"""
from __future__ import annotations

import math

import numpy as np

from tsquad_controller import kernel

__all__ = [
    "AVAILABLE"
]


AVAILABLE = kernel.AVAILABLE

if AVAILABLE:
    import numba

    step_fleet = kernel.step_fleet
    step_fleet_i = kernel.step_fleet_i
    _jit = numba.njit(cache=True, fastmath=False, nogil=True)
    # the per-step helpers of comm_kernel.run_comm (the same steps as ``run``), inlined at numba IR
    # level: as plain calls they cost the thesis cases ~35 % of their real-time factor. ``run``
    # keeps them written out: calling even the inlined helpers measured 4–9 % slower there (CPU
    # time, xy case, best of 7, alternated with the written-out loop), and the undelayed loop is
    # the one every experiment flies.
    _inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")

    @_jit
    def offsets_kernel(x, pairs, m, R, d, katt, krep, tau, max_step, planar, force, off, spring):
        """o_i for every follower (rows 1..n of x); m = 3 (x, y, z) or 4 (+ψ).

        planar: the z part of the move is replaced by the way back to the leader's altitude.
        spring = (k_spacing, D): the spacing spring (``spring_forces``), none when k_spacing = 0.
        """
        N = x.shape[0]
        idx = (6, 8, 10, 4)
        for i in range(1, N):
            r2 = 0.0
            for c in range(m):
                dc = x[i, idx[c]] - x[0, idx[c]]
                r2 += dc * dc
            r = math.sqrt(r2)
            if r > 1e-9:
                g = -katt * (r - R) / r
                for c in range(m):
                    force[i, c] = g * (x[i, idx[c]] - x[0, idx[c]])
            else:
                for c in range(m):
                    force[i, c] = 0.0
                force[i, 0] = katt * R
        for q in range(pairs.shape[0]):
            i = pairs[q, 0] + 1
            j = pairs[q, 1] + 1
            r2 = 0.0
            for c in range(m):
                dc = x[i, idx[c]] - x[j, idx[c]]
                r2 += dc * dc
            if r2 < d * d:
                r = math.sqrt(r2)
                if r > 1e-9:
                    g = -krep * (r - d) / r
                    for c in range(m):
                        fc = g * (x[i, idx[c]] - x[j, idx[c]])
                        force[i, c] += fc
                        force[j, c] -= fc
                else:
                    force[i, 0] += krep * d
                    force[j, 0] -= krep * d
        if spring[0] > 0.0:
            spring_forces(x, pairs, m, d, spring[1], spring[0], off, False, force)
        for i in range(1, N):
            if planar:
                force[i, 2] = -(x[i, 10] - x[0, 10]) / tau
            s2 = 0.0
            for c in range(m):
                s2 += (tau * force[i, c]) ** 2
            s = math.sqrt(s2)
            scale = 1.0
            if s > max_step:
                scale = max_step / s
            for c in range(m):
                off[i, c] = x[i, idx[c]] - x[0, idx[c]] + scale * tau * force[i, c]

    @_jit
    def anchored_kernel(x, pairs, m, R, d, katt, krep, tau, max_step, planar, gain, force, off, spring):
        """The anchored law (``offsets.anchored_slots``, docs/formation.md eq. A1–A2) for every follower:
        ``offsets_kernel``'s equations at each slot's position p̂_i = x_0 + off_i against the others'
        measured positions, then off_i ← off_i + γ clip(τ F_i, s_max). off (N, 4) holds the slots."""
        N = x.shape[0]
        idx = (6, 8, 10, 4)
        for i in range(1, N):
            r2 = 0.0
            for c in range(m):
                r2 += off[i, c] * off[i, c]
            r = math.sqrt(r2)
            if r > 1e-9:
                g = -katt * (r - R) / r
                for c in range(m):
                    force[i, c] = g * off[i, c]
            else:
                for c in range(m):
                    force[i, c] = 0.0
                force[i, 0] = katt * R
        for q in range(pairs.shape[0]):
            for side in range(2):
                i = pairs[q, side] + 1
                j = pairs[q, 1 - side] + 1
                r2 = 0.0
                for c in range(m):
                    dc = x[0, idx[c]] + off[i, c] - x[j, idx[c]]
                    r2 += dc * dc
                if r2 < d * d:
                    r = math.sqrt(r2)
                    if r > 1e-9:
                        g = -krep * (r - d) / r
                        for c in range(m):
                            force[i, c] += g * (x[0, idx[c]] + off[i, c] - x[j, idx[c]])
                    elif i < j:                   # coincident: the lower-numbered one along +x
                        force[i, 0] += krep * d
                    else:
                        force[i, 0] -= krep * d
        if spring[0] > 0.0:
            spring_forces(x, pairs, m, d, spring[1], spring[0], off, True, force)
        for i in range(1, N):
            if planar:
                force[i, 2] = -off[i, 2] / tau
            scale = gain * step_scale(force, i, m, tau, max_step)
            for c in range(m):
                off[i, c] += scale * tau * force[i, c]

    @_inline
    def step_scale(force, i, m, tau, max_step):
        """The factor ≤ 1 that limits the move τ F_i (m,) to the setpoint step limit s_max."""
        s2 = 0.0
        for c in range(m):
            s2 += (tau * force[i, c]) ** 2
        s = math.sqrt(s2)
        return max_step / s if s > max_step else 1.0

    @_jit
    def spring_forces(x, pairs, m, d, D, kspring, off, anchored, force):
        """The spacing spring (``potentials.spacing_spring_force``, docs/formation.md) added to force[i]
        of every follower i: of its partners in ``pairs`` within D of its measured position, the two
        nearest (3-D distance from where its law is evaluated: its measured position, or its slot
        x_0 + off_i when ``anchored``; ties: the lower number) that are farther than d each pull
        −k_spacing (r − d)(p_i − P_j)/r, the partners at their measured positions."""
        N = x.shape[0]
        idx = (6, 8, 10, 4)
        bd = np.full((N, 2), np.inf)
        bj = np.full((N, 2), -1, dtype=np.int64)
        for q in range(pairs.shape[0]):
            for side in range(2):
                i = pairs[q, side] + 1
                j = pairs[q, 1 - side] + 1
                rm2 = 0.0
                r2 = 0.0
                for c in range(3):
                    dm = x[i, idx[c]] - x[j, idx[c]]
                    rm2 += dm * dm
                    dc = (x[0, idx[c]] + off[i, c] if anchored else x[i, idx[c]]) - x[j, idx[c]]
                    r2 += dc * dc
                if rm2 > D * D:
                    continue
                r = math.sqrt(r2)
                if r < bd[i, 0] or (r == bd[i, 0] and j < bj[i, 0]):
                    bd[i, 1], bj[i, 1] = bd[i, 0], bj[i, 0]
                    bd[i, 0], bj[i, 0] = r, j
                elif r < bd[i, 1] or (r == bd[i, 1] and j < bj[i, 1]):
                    bd[i, 1], bj[i, 1] = r, j
        for i in range(1, N):
            for b in range(2):
                j = bj[i, b]
                r = bd[i, b]
                if j >= 0 and r > d and r > 1e-9:
                    g = -kspring * (r - d) / r
                    for c in range(m):
                        own = x[0, idx[c]] + off[i, c] if anchored else x[i, idx[c]]
                        force[i, c] += g * (own - x[j, idx[c]])

    @_inline
    def offsets_finite(off, m, k, status):
        """False (status = (k, follower)) if a follower's offset computed at step k is not finite."""
        for v in range(1, off.shape[0]):
            acc = 0.0
            for c in range(m):
                acc += off[v, c]
            if not math.isfinite(acc):
                status[0] = k
                status[1] = v
                return False
        return True

    @_inline
    def follower_row(ref, v, src, off, m):
        """Eq. 5.3: follower v's reference row from the leader's state or reference src (12,) and
        its offset off[v] (position, and ψ when m = 4); roll and pitch 0."""
        ref[v, 0] = 0.0
        ref[v, 1] = 0.0
        ref[v, 2] = 0.0
        ref[v, 3] = 0.0
        ref[v, 4] = src[4]
        ref[v, 5] = src[5]
        ref[v, 6] = src[6] + off[v, 0]
        ref[v, 7] = src[7]
        ref[v, 8] = src[8] + off[v, 1]
        ref[v, 9] = src[9]
        ref[v, 10] = src[10] + off[v, 2]
        ref[v, 11] = src[11]
        if m == 4:
            ref[v, 4] = src[4] + off[v, 3]

    @_inline
    def record(s, x, ref, rec_pos, rec_vel, rec_yaw, rec_ref):
        """Recording slot s: every vehicle's position, velocity, yaw and position reference."""
        for v in range(x.shape[0]):
            rec_pos[s, v, 0] = x[v, 6]
            rec_pos[s, v, 1] = x[v, 8]
            rec_pos[s, v, 2] = x[v, 10]
            rec_vel[s, v, 0] = x[v, 7]
            rec_vel[s, v, 1] = x[v, 9]
            rec_vel[s, v, 2] = x[v, 11]
            rec_yaw[s, v] = x[v, 4]
            rec_ref[s, v, 0] = ref[v, 6]
            rec_ref[s, v, 1] = ref[v, 8]
            rec_ref[s, v, 2] = ref[v, 10]

    @_inline
    def step_law(x, ref, dt, dist, has_dist, consts, buf):
        """One closed-loop step of the fleet: ``step_fleet`` (eq. 4.5), or ``step_fleet_i`` when
        ``consts`` (``ClosedLoop.fleet_consts``) carries integral states (docs/integral.md)."""
        if consts[7].shape[0] > 0:
            step_fleet_i(x, ref, dt, dist, has_dist, consts[0], consts[1], consts[2], consts[3], consts[4],
                         consts[5], consts[6], consts[7], buf)
        else:
            step_fleet(x, ref, dt, dist, has_dist, consts[0], consts[1], consts[2], consts[3], consts[4], buf)

    @_inline
    def advance(x, ref, k, dt, buf, dist, wind, wind_sub, Kw, consts, status):
        """Step k -> k + 1 of the whole fleet (wind force held over the step, see ``run``); False
        (status = (k + 1, vehicle)) if a vehicle's new state is not finite."""
        N = x.shape[0]
        nw = wind.shape[0]
        if nw > 0:
            sw = k // wind_sub
            for v in range(N):
                wv = wind[min(v, nw - 1), sw]
                dist[v, 0] = Kw[0] * wv[0]
                dist[v, 1] = Kw[1] * wv[1]
                dist[v, 2] = Kw[2] * wv[2]
        step_law(x, ref, dt, dist, nw > 0, consts, buf)
        # divergence: the sum of a row is finite iff the row is (short of overflow at
        # 1e308), so a non-finite state is caught right after the step that made it
        for v in range(N):
            acc = 0.0
            for j in range(12):
                x[v, j] = buf[v, j]
                acc += buf[v, j]
            if not math.isfinite(acc):
                status[0] = k + 1
                status[1] = v
                return False
        return True

    @_jit
    def run(x, lref, k0, k_end, timing, law, verlet, work, rec, consts, status, wind, wind_sub, Kw):
        """Advance x (N, 12) from step k0 to k_end (or the first neighbour-list expiry).

        lref (K+1, 12): leader reference at every step. The other arguments are tuples:
        ``timing`` = (dt s, steps per offset update, record every k steps);
        ``law`` = (m, R, d, k_att, k_rep, tau, max_step, planar, ff_mode, gain, k_spacing, D) of the offset
        law (ff_mode 0: eq. 5.3 on the leader's state, 1: on its reference; gain γ > 0: the anchored law,
        ``anchored_kernel``, with ``off`` its slots, set to the followers' positions at k = 0; 0: as
        printed; k_spacing > 0: the spacing spring over the partners within the sensing range D);
        ``verlet`` = (pairs (P, 2), anchor (N, 3), skin m); ``work`` = (buf (N, 12),
        force (N, 4), off (N, 4), ref (N, 12), dist (1, 3)) scratch arrays;
        ``rec`` = (rec_pos, rec_vel, rec_yaw, rec_ref) records; ``consts`` = ``ClosedLoop.fleet_consts``
        (``kernel.pack`` and the integral action's constants and states, ``step_law``).
        Wind: each vehicle v is pushed by the world force K_w ⊙ wind[min(v, Nw − 1), k // wind_sub] (N)
        held over step k — ``wind`` (Nw, S, 3) m/s, Nw = 1 (one shared field) or N (one each), or
        Nw = 0 for still air; ``Kw`` (3,) N·s/m, with ``consts`` packed on the plant's Kft = K_w
        (``tsquad_dynamics.wind.with_drag``) so the drag is −K_w ⊙ (v − v_w); ``dist`` then (N, 3).
        Returns the step index reached; x holds the state at that step. Recording slot of
        step k is k // rec_every. status (2,) int64: set to (k, vehicle) and k returned early
        if that vehicle's state at step k (or follower offset computed at step k) is not
        finite; else untouched.
        """
        dt, spu, rec_every = timing
        m, R, d, katt, krep, tau, max_step, planar, ff_mode, gain, kspring, D = law
        spring = (kspring, D)
        pairs, anchor, skin = verlet
        buf, force, off, ref, dist = work
        rec_pos, rec_vel, rec_yaw, rec_ref = rec
        N = x.shape[0]
        nw = wind.shape[0]
        idx = (6, 8, 10, 4)
        half_skin2 = 0.25 * skin * skin
        k = k0
        while k < k_end:
            if k % spu == 0:
                if skin < 1e300:
                    for v in range(1, N):
                        dx = x[v, 6] - anchor[v, 0]
                        dy = x[v, 8] - anchor[v, 1]
                        dz = x[v, 10] - anchor[v, 2]
                        if dx * dx + dy * dy + dz * dz > half_skin2:
                            return k
                if gain > 0.0:
                    if k == 0:                            # the slots start where the followers are
                        for v in range(1, N):
                            for c in range(m):
                                off[v, c] = x[v, idx[c]] - x[0, idx[c]]
                    anchored_kernel(x, pairs, m, R, d, katt, krep, tau, max_step, planar, gain, force, off, spring)
                else:
                    offsets_kernel(x, pairs, m, R, d, katt, krep, tau, max_step, planar, force, off, spring)
                for v in range(1, N):
                    acc = 0.0
                    for c in range(m):
                        acc += off[v, c]
                    if not math.isfinite(acc):
                        status[0] = k
                        status[1] = v
                        return k
            # references: the leader's own, the followers' by eq. 5.3
            for j in range(12):
                ref[0, j] = lref[k, j]
            for v in range(1, N):
                if ff_mode == 0:
                    src = x[0]
                else:
                    src = lref[k]
                ref[v, 0] = 0.0
                ref[v, 1] = 0.0
                ref[v, 2] = 0.0
                ref[v, 3] = 0.0
                ref[v, 4] = src[4]
                ref[v, 5] = src[5]
                ref[v, 6] = src[6] + off[v, 0]
                ref[v, 7] = src[7]
                ref[v, 8] = src[8] + off[v, 1]
                ref[v, 9] = src[9]
                ref[v, 10] = src[10] + off[v, 2]
                ref[v, 11] = src[11]
                if m == 4:
                    ref[v, 4] = src[4] + off[v, 3]
            if k % rec_every == 0:
                s = k // rec_every
                for v in range(N):
                    rec_pos[s, v, 0] = x[v, 6]
                    rec_pos[s, v, 1] = x[v, 8]
                    rec_pos[s, v, 2] = x[v, 10]
                    rec_vel[s, v, 0] = x[v, 7]
                    rec_vel[s, v, 1] = x[v, 9]
                    rec_vel[s, v, 2] = x[v, 11]
                    rec_yaw[s, v] = x[v, 4]
                    rec_ref[s, v, 0] = ref[v, 6]
                    rec_ref[s, v, 1] = ref[v, 8]
                    rec_ref[s, v, 2] = ref[v, 10]
            if nw > 0:
                sw = k // wind_sub
                for v in range(N):
                    wv = wind[min(v, nw - 1), sw]
                    dist[v, 0] = Kw[0] * wv[0]
                    dist[v, 1] = Kw[1] * wv[1]
                    dist[v, 2] = Kw[2] * wv[2]
            step_law(x, ref, dt, dist, nw > 0, consts, buf)
            k += 1
            # divergence: the sum of a row is finite iff the row is (short of overflow at
            # 1e308), so a non-finite state is caught right after the step that made it
            for v in range(N):
                acc = 0.0
                for j in range(12):
                    x[v, j] = buf[v, j]
                    acc += buf[v, j]
                if not math.isfinite(acc):
                    status[0] = k
                    status[1] = v
                    return k
        return k


if AVAILABLE:
    __all__ += ["step_fleet", "offsets_kernel", "offsets_finite", "follower_row", "record", "advance", "run"]


if AVAILABLE:
    __all__ += ["step_fleet_i", "anchored_kernel", "step_scale", "spring_forces", "step_law"]
