"""What ``controller_node`` decides, without ROS: reference selection, stale-input handling, hover hold.

The offline simulation of the graph (``tsquad_bringup.graph.metrics.simulate_graph``) runs this
same class, so the graph and its offline twin choose references and fall back identically.
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import PSI, X, Y, Z

__all__ = ["hold_reference", "StampedHistory", "ControllerLogic", "GainRedesign"]


def hold_reference(x: np.ndarray) -> np.ndarray:
    """Hover hold (12,) at the state's position and yaw: zero velocity, level attitude."""
    r = np.zeros(12)
    r[[X, Y, Z, PSI]] = x[[X, Y, Z, PSI]]
    return r


class StampedHistory:
    """The last ``depth`` (stamp [ns], value) pairs of one input, in stamp order; ``before(t)`` picks
    the latest stamped strictly before t (so a lock-step graph uses the previous step's inputs).
    The controller keeps its references in one, the formation node each of its inputs."""

    def __init__(self, depth: int = 8):
        self.items: list[tuple[int, np.ndarray]] = []
        self.depth = depth

    def put(self, stamp: int, value: np.ndarray) -> None:
        self.items.append((stamp, value))
        if len(self.items) > 1 and self.items[-2][0] > stamp:
            self.items.sort(key=lambda it: it[0])
        del self.items[:-self.depth]

    def before(self, t_ns: int):
        for stamp, ref in reversed(self.items):
            if stamp < t_ns:
                return stamp, ref
        return None


class ControllerLogic:
    """PDC–LQR (eq. 4.5) on the latest reference stamped before the state, or a hover hold.

    ``command(x, t_ns)`` -> (u (4,), holding: bool). A reference older than
    ``reference_timeout_ns`` (or none yet) switches to holding hover where the vehicle was
    when it was lost (``hold_reference``); a fresh one resumes tracking.
    """

    def __init__(self, ctrl, reference_timeout_ns: int):
        self.ctrl = ctrl
        self.timeout_ns = reference_timeout_ns
        self.refs = StampedHistory()
        self.hold = None       # the hold reference while holding

    def reference_for(self, x: np.ndarray, t_ns: int):
        """(x_ref (12,), holding: bool) for the state x (12,) at time t [ns]."""
        got = self.refs.before(t_ns)
        if got is not None and t_ns - got[0] <= self.timeout_ns:
            self.hold = None
            return got[1], False
        if self.hold is None:
            self.hold = hold_reference(x)
        return self.hold, True

    def command(self, x: np.ndarray, t_ns: int):
        ref, holding = self.reference_for(x, t_ns)
        one = getattr(self.ctrl, "control_one", None)       # PDC / hover LQR: the compiled step
        if one is not None:
            return one(x, ref), holding
        return self.ctrl.control(x[None, :], ref[None, :])[0], holding


class GainRedesign:
    """New local LQR gains for new weights, designed off the control path and swapped in whole.

    ``reason(ctrl, cfg)`` checks at once whether the weights of ``cfg`` (a ``ControllerConfig``)
    can stabilise every local model of ``ctrl`` (``lqr.lqr_unsolvable_reason``: None if so);
    ``start(ctrl, cfg)`` designs the new ``PDCController`` in a worker thread (~0.2 s for the nine
    models of the original set); ``poll()`` returns ``(controller, None)`` or ``(None, error)``
    once, when the design is done, else None. The caller swaps the controller it uses in one
    assignment, so a control step sees either the old gains or the new ones, never a mix.
    """

    def __init__(self):
        self._thread = None
        self._result = None

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._result is None

    @staticmethod
    def reason(ctrl, cfg) -> str | None:
        from .lqr import lqr_unsolvable_reason
        return lqr_unsolvable_reason(ctrl.ts.A, ctrl.ts.B, np.diag(cfg.Q), np.diag(cfg.R))

    def start(self, ctrl, cfg) -> None:
        import threading

        def design():
            from .pdc import PDCController
            try:
                new = PDCController(ctrl.p, ctrl.ops, cfg)
                new.compile_step()              # the swapped-in controller flies compiled at once
                self._result = (new, None)
            except Exception as exc:  # noqa: BLE001 - reported to the node, which keeps its gains
                self._result = (None, str(exc))

        self._result = None
        self._thread = threading.Thread(target=design, name="lqr-redesign", daemon=True)
        self._thread.start()

    def poll(self):
        if self._thread is None or self._result is None:
            return None
        out, self._thread, self._result = self._result, None, None
        return out
