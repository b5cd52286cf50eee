"""The one-line progress display of a flight: ``flying [####  ] t/T s sim  rtf  <status>``.

Redrawn in place on a terminal (4 Hz), one line every 2 s otherwise (a log file, CI)."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, duration: float, stream=sys.stderr):
        self.duration = duration
        self.stream = stream
        self.last = 0.0
        self.tty = stream.isatty()

    def show(self, t: float, rtf: float, extra="", force: bool = False) -> None:
        """``extra``: text, or a callable giving it (called only when the line is shown)."""
        now = time.monotonic()
        if not force and now - self.last < (0.25 if self.tty else 2.0):
            return
        self.last = now
        if callable(extra):
            extra = extra()
        frac = min(1.0, t / self.duration) if self.duration > 0 else 0.0
        bar = "#" * int(frac * 30)
        line = f"flying [{bar:<30}] {t:6.2f}/{self.duration:.2f} s sim  rtf {rtf:4.2f}  {extra}"
        if self.tty:
            self.stream.write("\r" + line + "  ")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def done(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
