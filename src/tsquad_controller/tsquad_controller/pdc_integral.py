"""PDC–LQR with integral action, ``pdc_i`` (beyond the thesis; docs/integral.md, issue 34).

Per vehicle, with e = x − x_ref (yaw wrapped) and the integral states q (4,) of eq. I1:

    q̇ = (e_x, e_y, e_z, e_ψ)                                                  (I1)
    A_aug,i = [[A_i, 0], [C, 0]],  B_aug,i = [[B_i], [0]]  (C picks x, y, z, ψ)   (I2)
    [K_i  K_q,i] = LQR(A_aug,i, B_aug,i, diag(Q_state, Q_int), R)                (I3)
    ē = e with its position part scaled to length ≤ p_max                      (I4)
    u = u_ff(x) − Σ_i μ_i(ξ) (K_i ē + K_q,i q)                                  (eq. 4.5 blend)
    q ← clip(q + Δt · clip((ē_x, ē_y, ē_z, e_ψ), ±q̇_max), ±q_max)                             (I5)
        held while a rotor of u saturates or ‖p − p_ref‖ > r_zone (anti-windup)

u_ff, μ_i and the heading frame are eq. 4.5's (``pdc.PDCController``); with the heading frame the
horizontal integrals (q_x, q_y) are rotated by ψ_i − ψ as the horizontal errors are. "A rotor
saturates" means the command's rotor speeds (eq. 3.3 inverted with the *design* b, d) leave
[0, ω_max²]: the controller's own allocation, so the test needs no feedback from the plant.
The law is stateful (one call per control period Δt = 1/``cfg.rate_hz``), like the PID.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from tsquad_dynamics.model import PSI, X, Y, Z, hover_input, rotor_speeds_sq
from tsquad_msgs_py.params_file import ConfigError

from .lqr import closed_loop_max_real_eig, lqr_gains, lqr_unsolvable_reason
from .pdc import PDCController, tracking_error

__all__ = [
    "INTEGRATED", "N_INT", "augment", "augmented_weights", "integral_design_reason", "PDCIController"
]

#: state indices of the integrated errors, in integral-state order (eq. I1)
INTEGRATED = (X, Y, Z, PSI)
N_INT = len(INTEGRATED)


def augment(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A_aug, B_aug) of eq. I2: (M, 12, 12), (M, 12, 4) -> (M, 16, 16), (M, 16, 4)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    M, n = A.shape[0], A.shape[1]
    A_aug = np.zeros((M, n + N_INT, n + N_INT))
    A_aug[:, :n, :n] = A
    A_aug[:, n + np.arange(N_INT), list(INTEGRATED)] = 1.0
    B_aug = np.zeros((M, n + N_INT, B.shape[2]))
    B_aug[:, :n] = B
    return A_aug, B_aug


def augmented_weights(cfg) -> tuple[np.ndarray, np.ndarray]:
    """(Q_aug (16, 16), R (4, 4)) of eq. I3 from a ``ControllerConfig``."""
    ic = cfg.integral
    return np.diag(np.concatenate([ic.state_Q, ic.Q])), np.diag(ic.R)


def integral_design_reason(ts, cfg) -> tuple[str, str] | None:
    """Why eq. I3 has no stabilising gain for some local model of ``ts`` with ``cfg``'s weights, as
    (parameter, reason), or None. The parameter is ``controller.integral.Q_diag`` when the weights
    of the 12 states alone would do (so the integral weights are to blame), else
    ``controller.integral.state_Q_diag`` (or ``controller.integral.R_diag``). Milliseconds (PBH tests)."""
    Qa, R = augmented_weights(cfg)
    base = lqr_unsolvable_reason(ts.A, ts.B, np.diag(cfg.integral.state_Q), R)
    if base is not None:
        return ("controller.integral.R_diag" if "R must" in base else "controller.integral.state_Q_diag"), base
    A_aug, B_aug = augment(ts.A, ts.B)
    why = lqr_unsolvable_reason(A_aug, B_aug, Qa, R)
    return None if why is None else ("controller.integral.Q_diag", why)


class PDCIController(PDCController):
    """Eq. 4.5 with integral action (module doc), batched over vehicles; stateful like the PID.

    Attributes beyond ``PDCController``'s: ``K`` (M, 4, 12) the state part K_i of eq. I3 (what
    the PDC machinery blends), ``K_int`` (M, 4, 4) the integral part K_q,i, ``K_aug`` (M, 4, 16);
    ``dt`` the integration period, s; ``state`` (N, 8) per vehicle: q (m·s, m·s, m·s, rad·s) then
    four flags, 1.0 while that integral is held at its clamp (what a node reports, once per episode).
    """

    name = "pdc_i"

    def __init__(self, p, ops, cfg):
        # the law's own heading-frame setting (controller.integral.heading_frame) replaces eq. 4.5's
        super().__init__(p, ops, replace(cfg, heading_frame=bool(cfg.integral.heading_frame)))

    def _design_gains(self) -> np.ndarray:
        why = integral_design_reason(self.ts, self.cfg)
        if why is not None:
            raise ConfigError(self.cfg.source, why[0],
                              f"no stabilising LQR gain with integral action for the {self.ops.name} operating "
                              f"points: {why[1]}")
        A_aug, B_aug = augment(self.ts.A, self.ts.B)
        Qa, R = augmented_weights(self.cfg)
        try:
            self.K_aug = lqr_gains(A_aug, B_aug, Qa, R)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ConfigError(self.cfg.source, "controller.integral.Q_diag",
                              f"no stabilising LQR gain with integral action ({exc})") from None
        self.K_int = np.ascontiguousarray(self.K_aug[:, :, 12:])
        #: (4, M*4): q @ K_int_stack gives every local integral feedback at once
        self.K_int_stack = np.ascontiguousarray(self.K_int.transpose(2, 0, 1).reshape(N_INT, -1))
        ic = self.cfg.integral
        self.error_limit = float(ic.error_limit_m)
        self.input_limit = np.asarray(ic.input_limit, dtype=float)
        self.limit = np.asarray(ic.limit, dtype=float)
        self.zone = float(ic.zone_m)
        self.dt = 1.0 / self.cfg.rate_hz
        self.state = None
        return np.ascontiguousarray(self.K_aug[:, :, :12])

    @property
    def closed_loop_max_real_eig(self) -> float:
        """max Re eig(A_aug,i − B_aug,i [K_i K_q,i]) over the local models, 1/s (eq. I3)."""
        return closed_loop_max_real_eig(*augment(self.ts.A, self.ts.B), self.K_aug)

    def reset(self) -> None:
        """Zero the integral states (the next call starts from q = 0)."""
        self.state = None

    def _states(self, n: int) -> np.ndarray:
        """The (n, 8) integral states (zeros the first time, or when the number of vehicles changes)."""
        if self.state is None or self.state.shape[0] != n:
            self.state = np.zeros((n, 2 * N_INT))
        return self.state

    def limited_error(self, x: np.ndarray, x_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ē (N, 12) of eq. I4: the tracking error with its position part scaled to ≤ p_max,
        ‖p − p_ref‖ (N,) before the scaling, m)."""
        e = tracking_error(x, x_ref)
        pos = e[..., [X, Y, Z]]
        n = np.sqrt(pos[..., 0] * pos[..., 0] + pos[..., 1] * pos[..., 1] + pos[..., 2] * pos[..., 2])
        scale = np.where(n > self.error_limit, self.error_limit / np.maximum(n, 1e-300), 1.0)
        e[..., [X, Y, Z]] = pos * scale[..., None]
        return e, n

    def _rotated_integrals(self, x: np.ndarray, q: np.ndarray) -> np.ndarray:
        """q per model (N, M, 4), (q_x, q_y) rotated by ψ_i − ψ when the heading frame is on."""
        qm = np.broadcast_to(q[:, None, :], (q.shape[0], self.ops.size, N_INT)).copy()
        if self.cfg.heading_frame:
            delta = self.ops.centres[:, 2] - x[:, PSI, None]
            c, s = np.cos(delta), np.sin(delta)
            qm[..., 0] = c * q[:, None, 0] - s * q[:, None, 1]
            qm[..., 1] = s * q[:, None, 0] + c * q[:, None, 1]
        return qm

    def blended_integral_gain(self, x: np.ndarray) -> np.ndarray:
        """Σ_i μ_i K_q,i (N, 4, 4) at states x (N, 12), rotation included (u = … − this @ q)."""
        mu = self.memberships(x)
        eye = np.broadcast_to(np.eye(N_INT), (x.shape[0], N_INT, N_INT))
        cols = [np.einsum("nm,mkj,nmj->nk", mu, self.K_int, self._rotated_integrals(x, eye[:, :, j]))
                for j in range(N_INT)]
        return np.stack(cols, axis=-1)

    def _state_part(self, x: np.ndarray, e: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """u_ff(x) − Σ μ_i K_i ē (N, 4): eq. 4.5 on the limited error."""
        local = (e @ self.K_stack).reshape(e.shape[:-1] + (self.ops.size, 4))
        if self.cfg.heading_frame:
            local += np.einsum("...mj,mkj->...mk", self._heading_correction(x, e), self._K_horizontal)
        return hover_input(x, self.p, self.cfg.min_cos) - np.einsum("...m,...mk->...k", mu, local)

    def command(self, x: np.ndarray, x_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u (N, 4), ē (N, 12), ‖p − p_ref‖ (N,)) from the current integral states (not advanced)."""
        x = np.asarray(x, dtype=float)
        q = self._states(x.shape[0])[:, :N_INT]
        e, dist = self.limited_error(x, x_ref)
        mu = self.memberships(x)
        integral = np.einsum("nm,mkj,nmj->nk", mu, self.K_int, self._rotated_integrals(x, q))
        return self._state_part(x, e, mu) - integral, e, dist

    def saturates(self, u: np.ndarray) -> np.ndarray:
        """(N,) True where a rotor speed of u (eq. 3.3 inverted, design b, d) leaves [0, ω_max²]."""
        w2 = rotor_speeds_sq(u, self.p)
        return np.any((w2 < 0.0) | (w2 > self.p.omega_max ** 2), axis=-1)

    def integrate(self, u: np.ndarray, e: np.ndarray, dist: np.ndarray) -> None:
        """Advance q by one period (eq. I5): the clipped error, not where u saturates a rotor or the
        position error ``dist`` (N,) is beyond the zone, clamped."""
        st = self._states(u.shape[0])
        rate = np.clip(e[:, list(INTEGRATED)], -self.input_limit, self.input_limit)
        hold = self.saturates(u) | (dist > self.zone)
        q = np.where(hold[:, None], st[:, :N_INT], st[:, :N_INT] + self.dt * rate)
        st[:, :N_INT] = np.clip(q, -self.limit, self.limit)
        st[:, N_INT:] = (np.abs(q) >= self.limit).astype(float)

    def control(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """u (N, 4) for states and references (N, 12) — then q advances by one period (eq. I5)."""
        x = np.asarray(x, dtype=float)
        single = x.ndim == 1
        if single:
            x = x[None]
        x_ref = np.broadcast_to(np.asarray(x_ref, dtype=float), x.shape)
        u, e, dist = self.command(x, x_ref)
        self.integrate(u, e, dist)
        return u[0] if single else u

    def compile_step(self) -> bool:
        """Build the compiled one-vehicle step (``kernel.OneVehiclePDCI``), as ``PDCController.compile_step``;
        ``control_one`` (inherited) then flies it, advancing q, and the numpy ``control`` until it is built."""
        with self._fast_lock:
            if self._fast is not None:
                return bool(self._fast) and self._fast != "loading"
            self._fast = "loading"
        try:
            from . import kernel
            fast = kernel.OneVehiclePDCI(self) if kernel.AVAILABLE else False
            if fast:        # the first call loads the compiled code; it must not move q
                saved = None if self.state is None else self.state.copy()
                fast(np.zeros(12), np.zeros(12))
                self.state = saved
        except Exception:       # noqa: BLE001 - the numpy path is always there
            fast = False
        self._fast = fast
        self._fast_done.set()
        return bool(fast)

    def bumpless_start(self, x: np.ndarray, x_ref: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Set q so that this law's next command equals ``u_prev`` (N, 4), the previous law's last
        command at the same state (bumpless switch-on, docs/integral.md §4); q is clamped to ±q_max,
        so the command then differs by at most ‖Σ μ_i K_q,i‖ times what the clamp removed. Returns
        the command this law gives now (N, 4), without advancing q."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        x_ref = np.broadcast_to(np.asarray(x_ref, dtype=float), x.shape)
        st = self._states(x.shape[0])
        st[:] = 0.0
        u0 = self.command(x, x_ref)[0]                   # q = 0: the state part alone
        Kq = self.blended_integral_gain(x)
        q = np.einsum("nij,nj->ni", np.linalg.pinv(Kq), u0 - np.atleast_2d(u_prev))
        st[:, :N_INT] = np.clip(q, -self.limit, self.limit)
        st[:, N_INT:] = (np.abs(q) >= self.limit).astype(float)
        return self.command(x, x_ref)[0]
