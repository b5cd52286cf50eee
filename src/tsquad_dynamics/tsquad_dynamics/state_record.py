"""A vehicle's ground-truth record: its true state at every tick, written by the host that flies it.

Rows of ``ROW`` (stamp in ns of the node's clock, whether a pose was published on that tick, the
12-state) appended to a binary file and flushed every ``flush_every`` rows, so a run whose
network was cut (``tsquad launch --hosts netns --partition``) is still measured from what each
host recorded itself, and a killed node loses at most the last flush period.

The same rows hold the references a ``formation_node`` or ``leader_node`` published
(``reference_record``: stamp, 0, the 12-state reference), from which ``tsquad launch`` measures an
unrecorded lock-step flight (``tsquad_bringup.graph.monitor``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["ROW", "StateRecord", "read_state_record", "read_last_row"]


ROW = np.dtype([("stamp_ns", "<i8"), ("pose", "<i8"), ("x", "<f8", (12,))])


class StateRecord:
    def __init__(self, path: str | Path, flush_every: int = 50):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self._row = np.zeros(1, ROW)
        self._n = 0
        self.flush_every = max(1, int(flush_every))

    def write(self, stamp_ns: int, x: np.ndarray, pose: bool) -> None:
        r = self._row[0]
        r["stamp_ns"] = stamp_ns
        r["pose"] = 1 if pose else 0
        r["x"] = x
        self._f.write(self._row.tobytes())
        self._n += 1
        if self._n % self.flush_every == 0:
            self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def read_state_record(path: str | Path) -> np.ndarray:
    """The rows of a record (a partial last row, from a killed writer, is dropped)."""
    raw = Path(path).read_bytes()
    n = len(raw) // ROW.itemsize
    return np.frombuffer(raw[:n * ROW.itemsize], dtype=ROW)


def read_last_row(path: str | Path):
    """The newest complete row of a record being written (None if it has none, or no file yet)."""
    try:
        with open(path, "rb") as fh:
            n = fh.seek(0, 2) // ROW.itemsize
            if n == 0:
                return None
            fh.seek((n - 1) * ROW.itemsize)
            return np.frombuffer(fh.read(ROW.itemsize), dtype=ROW)[0]
    except OSError:
        return None
