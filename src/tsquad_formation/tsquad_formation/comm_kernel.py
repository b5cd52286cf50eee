"""Compiled fleet loop with delayed, lossy formation inputs (numba; docs/delay.md).

The anchored law (``law`` gain γ > 0, docs/formation.md "Anchored law") evaluates the same equations at
each receiver's slot (its offset, started at its own pose minus its view of the leader) and moves the
slot by γ of the step, as ``fleet_kernel.anchored_kernel`` does.

``run_comm`` is ``fleet_kernel.run`` with each follower's own view of the fleet: the law of
docs/readings.md §5 (the equations of ``fleet_kernel.offsets_kernel``, per receiver, in the same
order of summation, so an ideal link reproduces the undelayed flight bit for bit) reads, instead
of the fleet's current state, the newest message that has *arrived* on each of its links:

* link (i, 0): the leader's odometry (full state, sent every ``p_odom`` steps);
* link (i, j), j = 1..n, j ≠ i: follower j's pose (position and yaw, every ``p_pose`` steps);
* link (i, N): the leader's reference (``lref`` at its send step, with ``lacc``, every ``p_ref``);
* its own pose: the newest sample of its own pose stream, never late nor lost (same host).

``fleet_comm.plan_links`` draws every message's delay and loss beforehand and gives, per link,
the delivered messages in arrival order (``arr_step``, ``arr_msg``, ``count``); the kernel keeps,
per link, the two newest stamps delivered so far (``last``; what ``StampedHistory`` holds) by
walking a pointer (``ptr``) — O(messages), no search. An input older than ``timeout_steps`` is not
used (``formation_node``'s ``odom_timeout_s``): a stale neighbour is left out of the sum; without a
fresh leader odometry a follower computes no new offset and, like the node, publishes nothing, so
its reference row is held (the graph's controller holds it for ``reference_timeout_s``, then hovers);
before its first update a follower holds hover where it starts. ``predict`` moves each input from
its stamp to the current step with ``delay.extrapolate`` / ``delay.secant_velocity`` (eq. D1–D3),
the functions ``formation_node`` uses, here compiled.
"""
from __future__ import annotations

import math

import numpy as np

from . import delay, fleet_kernel

__all__ = [
    "AVAILABLE"
]


AVAILABLE = fleet_kernel.AVAILABLE

if AVAILABLE:
    import numba

    _jit = numba.njit(cache=True, fastmath=False, nogil=True)
    extrapolate = _jit(delay.extrapolate)
    extrapolate_jerk = _jit(delay.extrapolate_jerk)
    secant_velocity = _jit(delay.secant_velocity)
    clip_horizon = _jit(delay.clip_horizon)
    record = fleet_kernel.record
    advance = fleet_kernel.advance
    follower_row = fleet_kernel.follower_row
    offsets_finite = fleet_kernel.offsets_finite

    @_jit
    def deliver(i, j, k, arr_step, arr_msg, count, ptr, last):
        """Every message of link (i, j) that has arrived by step k joins the link's two newest."""
        q = ptr[i, j]
        while q < count[i, j] and arr_step[i, j, q] <= k:
            msg = arr_msg[i, j, q]
            if msg > last[i, j, 0]:
                last[i, j, 1] = last[i, j, 0]
                last[i, j, 0] = msg
            elif msg > last[i, j, 1] and msg != last[i, j, 0]:
                last[i, j, 1] = msg
            q += 1
        ptr[i, j] = q

    @_jit
    def leader_view(i, k, dt, p_odom, predict, timeout_steps, max_h, last, odom_hist, out):
        """Receiver i's leader state at step k into out (12,): the newest odometry delivered, with
        predict its position moved by velocity × age (eq. D1). False if none or stale."""
        msg = last[i, 0, 0]
        if msg < 0:
            return False
        age = k - msg * p_odom
        if age > timeout_steps:
            return False
        for j in range(12):
            out[j] = odom_hist[msg, j]
        if predict:
            h = clip_horizon(age * dt, max_h)
            prev = last[i, 0, 1]
            for c in range(3):
                a = 0.0
                if prev >= 0:
                    a = secant_velocity(odom_hist[msg, 7 + 2 * c], odom_hist[prev, 7 + 2 * c], msg * p_odom * dt,
                                        prev * p_odom * dt)
                out[6 + 2 * c] = extrapolate(odom_hist[msg, 6 + 2 * c], odom_hist[msg, 7 + 2 * c], a, h)
                out[7 + 2 * c] = odom_hist[msg, 7 + 2 * c] + a * h
        return True

    @_jit
    def reference_view(i, k, dt, p_ref, predict, timeout_steps, max_h, last, lref, lacc, out):
        """Receiver i's leader reference at step k into out (12,): the newest delivered, with
        predict moved by eq. D2 (velocity and acceleration, yaw by its rate). False if none/stale."""
        N = last.shape[1] - 1
        msg = last[i, N, 0]
        if msg < 0:
            return False
        ks = msg * p_ref
        age = k - ks
        if age > timeout_steps:
            return False
        for j in range(12):
            out[j] = lref[ks, j]
        if predict:
            h = clip_horizon(age * dt, max_h)
            prev = last[i, N, 1]
            for c in range(3):
                a = lacc[ks, c]
                jerk = 0.0
                if prev >= 0:
                    jerk = secant_velocity(a, lacc[prev * p_ref, c], ks * dt, prev * p_ref * dt)
                out[6 + 2 * c] = extrapolate_jerk(lref[ks, 6 + 2 * c], lref[ks, 7 + 2 * c], a, jerk, h)
                out[7 + 2 * c] = extrapolate(lref[ks, 7 + 2 * c], a, jerk, h)
            out[4] = lref[ks, 4] + lref[ks, 5] * h
        return True

    @_jit
    def neighbour_view(i, j, k, dt, p_pose, m, predict, timeout_steps, max_h, last, pose_hist, out):
        """Receiver i's view of follower j at step k into out (m,): the newest pose delivered, with
        predict its position moved by the secant velocity of its two newest poses (eq. D3, D1)."""
        msg = last[i, j, 0]
        if msg < 0:
            return False
        age = k - msg * p_pose
        if age > timeout_steps:
            return False
        for c in range(m):
            out[c] = pose_hist[msg, j, c]
        if not predict:
            return True
        h = clip_horizon(age * dt, max_h)
        prev = last[i, j, 1]
        if prev >= 0:
            s1 = msg * p_pose * dt
            s0 = prev * p_pose * dt
            for c in range(3):
                v = secant_velocity(pose_hist[msg, j, c], pose_hist[prev, j, c], s1, s0)
                out[c] = extrapolate(pose_hist[msg, j, c], v, 0.0, h)
        return True

    @_jit
    def receiver_offset(i, own, lead, nbp, nb_ok, m, R, d, katt, krep, tau, max_step, planar, force, off,
                        meas, spring):
        """o_i from receiver i's views (``fleet_kernel.offsets_kernel``'s equations and order):
        own (m,) where its law is evaluated (its pose, or its slot), lead (12,) the leader, nbp (N, 4) /
        nb_ok (N,) the neighbours seen; meas (m,) its pose and spring = (k_spacing, D) for the spacing
        spring (``fleet_kernel.spring_forces``: the two nearest seen within D of its pose)."""
        N = nbp.shape[0]
        idx = (6, 8, 10, 4)
        r2 = 0.0
        for c in range(m):
            dc = own[c] - lead[idx[c]]
            r2 += dc * dc
        r = math.sqrt(r2)
        if r > 1e-9:
            g = -katt * (r - R) / r
            for c in range(m):
                force[i, c] = g * (own[c] - lead[idx[c]])
        else:
            for c in range(m):
                force[i, c] = 0.0
            force[i, 0] = katt * R
        for j in range(1, N):
            if j == i or not nb_ok[j]:
                continue
            r2 = 0.0
            for c in range(m):
                dc = own[c] - nbp[j, c]
                r2 += dc * dc
            if r2 < d * d:
                r = math.sqrt(r2)
                if r > 1e-9:
                    g = -krep * (r - d) / r
                    for c in range(m):
                        force[i, c] += g * (own[c] - nbp[j, c])
                elif i < j:                       # coincident: the lower-numbered one along +x
                    force[i, 0] += krep * d
                else:
                    force[i, 0] -= krep * d
        if spring[0] > 0.0:
            receiver_spring(i, own, meas, nbp, nb_ok, m, d, spring[0], spring[1], force)
        if planar:
            force[i, 2] = -(own[2] - lead[10]) / tau
        s2 = 0.0
        for c in range(m):
            s2 += (tau * force[i, c]) ** 2
        s = math.sqrt(s2)
        scale = 1.0
        if s > max_step:
            scale = max_step / s
        for c in range(m):
            off[i, c] = own[c] - lead[idx[c]] + scale * tau * force[i, c]

    @_jit
    def receiver_spring(i, own, meas, nbp, nb_ok, m, d, kspring, D, force):
        """The spacing spring on receiver i from its views (``fleet_kernel.spring_forces``'s rule)."""
        N = nbp.shape[0]
        r0, r1, j0, j1 = math.inf, math.inf, -1, -1
        for j in range(1, N):                      # ascending: a tie keeps the lower number first
            if j == i or not nb_ok[j]:
                continue
            rm2 = 0.0
            r2 = 0.0
            for c in range(3):
                rm2 += (meas[c] - nbp[j, c]) ** 2
                r2 += (own[c] - nbp[j, c]) ** 2
            if rm2 > D * D:
                continue
            r = math.sqrt(r2)
            if r < r0:
                r1, j1 = r0, j0
                r0, j0 = r, j
            elif r < r1:
                r1, j1 = r, j
        for b in range(2):
            r, j = (r0, j0) if b == 0 else (r1, j1)
            if j >= 0 and r > d and r > 1e-9:
                g = -kspring * (r - d) / r
                for c in range(m):
                    force[i, c] += g * (own[c] - nbp[j, c])

    @_jit
    def run_comm(x, lref, lacc, k0, k_end, timing, law, links, views, hist, work, rec, consts, status,
                 wind, wind_sub, Kw):
        """Advance x (N, 12) from step k0 to k_end with delayed inputs (module doc).

        As ``fleet_kernel.run`` (timing, law, rec, consts, status, wind), and:
        lacc (K+1, 3) the leader's reference acceleration, m/s²;
        ``links`` = (periods (3,) int64 = steps between odometry / pose / reference messages,
        arr_step, arr_msg (N, N+1, M) int64, count, ptr (N, N+1) int64, last (N, N+1, 2) int64);
        ``views`` = (predict bool, timeout_steps int, max_h s, live (N,) bool: follower has a
        reference); ``hist`` = (odom_hist (M_o, 12) the leader's odometry as sent, pose_hist
        (M_p, N, 4) every pose as sent: x, y, z, ψ); ``work`` = (buf (N, 12), force (N, 4),
        off (N, 4), ref (N, 12) — follower rows preset to their hover hold —, dist, lead (12,),
        base (12,), own (4,), nbp (N, 4), nb_ok (N,) bool). Returns the step index reached."""
        dt, spu, rec_every = timing
        m, R, d, katt, krep, tau, max_step, planar, ff_mode, gain, kspring, D = law
        spring = (kspring, D)
        periods, arr_step, arr_msg, count, ptr, last = links
        predict, timeout_steps, max_h, live = views
        odom_hist, pose_hist = hist
        buf, force, off, ref, dist, lead, base, own, nbp, nb_ok = work
        rec_pos, rec_vel, rec_yaw, rec_ref = rec
        p_odom, p_pose, p_ref = periods[0], periods[1], periods[2]
        N = x.shape[0]
        idx = (6, 8, 10, 4)
        slot = np.empty(4)
        meas = np.empty(4)
        k = k0
        while k < k_end:
            # messages sent at step k: the state they carry
            if k % p_odom == 0:
                for j in range(12):
                    odom_hist[k // p_odom, j] = x[0, j]
            if k % p_pose == 0:
                s = k // p_pose
                for v in range(N):
                    pose_hist[s, v, 0] = x[v, 6]
                    pose_hist[s, v, 1] = x[v, 8]
                    pose_hist[s, v, 2] = x[v, 10]
                    pose_hist[s, v, 3] = x[v, 4]
            for i in range(1, N):
                deliver(i, 0, k, arr_step, arr_msg, count, ptr, last)
                deliver(i, N, k, arr_step, arr_msg, count, ptr, last)
            if k % spu == 0:
                so = k // p_pose
                for i in range(1, N):
                    if not leader_view(i, k, dt, p_odom, predict, timeout_steps, max_h, last, odom_hist, lead):
                        continue                   # no fresh leader odometry: nothing published
                    for j in range(1, N):
                        nb_ok[j] = False
                        if j != i:
                            deliver(i, j, k, arr_step, arr_msg, count, ptr, last)
                            nb_ok[j] = neighbour_view(i, j, k, dt, p_pose, m, predict, timeout_steps, max_h,
                                                      last, pose_hist, nbp[j])
                    for c in range(m):
                        own[c] = pose_hist[so, i, c]
                        meas[c] = own[c]
                    if gain > 0.0:                 # the anchored law: evaluated at the slot (fleet_kernel)
                        for c in range(m):
                            slot[c] = off[i, c] if live[i] else own[c] - lead[idx[c]]
                            own[c] = lead[idx[c]] + slot[c]
                    receiver_offset(i, own, lead, nbp, nb_ok, m, R, d, katt, krep, tau, max_step, planar,
                                    force, off, meas, spring)
                    if gain > 0.0:
                        for c in range(m):
                            off[i, c] = slot[c] + gain * (off[i, c] - (own[c] - lead[idx[c]]))
                    live[i] = True
                if not offsets_finite(off, m, k, status):
                    return k
            for j in range(12):
                ref[0, j] = lref[k, j]
            for v in range(1, N):
                if not live[v]:
                    continue                       # hover hold / last reference kept
                ok = False
                if ff_mode == 1:
                    ok = reference_view(v, k, dt, p_ref, predict, timeout_steps, max_h, last, lref, lacc, base)
                if not ok:                         # eq. 5.3 on the state (formation_node's fallback too)
                    ok = leader_view(v, k, dt, p_odom, predict, timeout_steps, max_h, last, odom_hist, base)
                if ok:
                    follower_row(ref, v, base, off, m)
            if k % rec_every == 0:
                record(k // rec_every, x, ref, rec_pos, rec_vel, rec_yaw, rec_ref)
            if not advance(x, ref, k, dt, buf, dist, wind, wind_sub, Kw, consts, status):
                return k + 1
            k += 1
        return k


if AVAILABLE:
    __all__ += [
        "extrapolate", "extrapolate_jerk", "secant_velocity", "clip_horizon", "record", "advance", "follower_row",
        "offsets_finite", "deliver", "leader_view", "reference_view", "neighbour_view", "receiver_offset", "run_comm"
    ]


if AVAILABLE:
    __all__ += ["receiver_spring"]
