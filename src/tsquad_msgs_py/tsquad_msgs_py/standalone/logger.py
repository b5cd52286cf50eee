"""rclpy-like logger writing ``[LEVEL] [stamp] [name]: message`` to stderr."""
from __future__ import annotations

import sys
import time

LEVELS = {"debug": 10, "info": 20, "warn": 30, "warning": 30, "error": 40, "fatal": 50}


class Logger:
    def __init__(self, name: str, level: str = "info"):
        self.name = name
        self.level = LEVELS.get(str(level).lower(), 20)
        self._once: set = set()
        self._last: dict = {}

    def get_child(self, suffix: str) -> "Logger":
        return Logger(f"{self.name}.{suffix}", self._level_name())

    def _level_name(self):
        return next(k for k, v in LEVELS.items() if v == self.level)

    def set_level(self, level) -> None:
        self.level = LEVELS[str(level).lower()] if isinstance(level, str) else int(level)

    def get_effective_level(self) -> int:
        return self.level

    def _log(self, lvl: str, msg, once=False, throttle_duration_sec=None, skip_first=False, **_):
        if LEVELS[lvl] < self.level:
            return False
        key = (lvl, str(msg)) if once else None
        if once:
            if key in self._once:
                return False
            self._once.add(key)
        if throttle_duration_sec:
            now = time.monotonic()
            k = (lvl, str(msg))
            if now - self._last.get(k, -1e18) < throttle_duration_sec:
                return False
            self._last[k] = now
        t = time.time()
        print(f"[{lvl.upper() if lvl != 'warning' else 'WARN'}] [{t:.9f}] [{self.name}]: {msg}",
              file=sys.stderr, flush=True)
        return True

    def debug(self, msg, **kw):
        return self._log("debug", msg, **kw)

    def info(self, msg, **kw):
        return self._log("info", msg, **kw)

    def warning(self, msg, **kw):
        return self._log("warn", msg, **kw)

    warn = warning

    def error(self, msg, **kw):
        return self._log("error", msg, **kw)

    def fatal(self, msg, **kw):
        return self._log("fatal", msg, **kw)
