"""Spin-until helpers for the graph tests (no sleeps as synchronisation)."""
import time


def spin_until(ex, cond, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.02)
    return cond()


class CapturingLogger:
    """Wraps a node logger, keeping every message (to assert warnings)."""

    def __init__(self, inner):
        self.inner = inner
        self.records = []

    def __getattr__(self, item):
        return getattr(self.inner, item)

    def _rec(self, lvl, msg, **kw):
        self.records.append((lvl, str(msg)))
        return getattr(self.inner, lvl)(msg, **kw)

    def info(self, msg, **kw):
        return self._rec("info", msg, **kw)

    def warning(self, msg, **kw):
        return self._rec("warning", msg, **kw)

    warn = warning

    def error(self, msg, **kw):
        return self._rec("error", msg, **kw)

    def text(self, lvl=None):
        return "\n".join(m for lv, m in self.records if lvl is None or lv == lvl)
