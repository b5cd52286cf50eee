"""Benchmark results as data: every bench appends its result to ``bench/results/<bench>.jsonl``.

One JSON object per line, oldest first::

    {"date": "2026-12-24T18:16:00Z",            # UTC, ISO 8601, when the run ended
     "commit": "63e836f…", "dirty": true,       # git rev-parse HEAD; dirty only if the tree had changes
     "command": "python bench/core.py --ops uniform",   # the argv as run
     "machine": {"cores": 2, "load_avg": [1.2, 1.0, 0.9], "python": "3.11.2", "numpy": "1.26.4",
                 "cyclonedds": "0.10.5", "numba": "0.60.0", "python_loop_ms": 75.1, "sleep_wake_us": 24.0},
     "note": "…",                               # optional: $TSQUAD_BENCH_NOTE, e.g. "machine shared"
     "result": {…}}                             # what the bench prints as its last line

Entries copied from the old prose log carry ``"source": "transcribed from the log of <date>"``
instead of a command that ran here; ``docs/performance.md`` names the entry each figure comes
from. ``TSQUAD_BENCH_RECORD=0`` runs a bench without appending (a child run, a try-out).
``python_loop_ms`` and ``sleep_wake_us`` are how fast this VM was at the time (``machine()``):
the second follows what a node costs here, the first does not (docs/performance.md).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS_DIR = HERE / "results"


def sleep_wake(seconds: float = 1.0) -> float:
    """CPU time of one wake-up of a 100 Hz ``time.sleep`` loop run for ``seconds``, in µs
    (``bench/wakeup.py``'s ``sleep_wake_us``)."""
    c0, w0, n = time.process_time(), time.monotonic(), 0
    while time.monotonic() - w0 < seconds:
        time.sleep(0.01)
        n += 1
    return (time.process_time() - c0) / n * 1e6


def machine(speed: bool = True) -> dict:
    """What the machine is and, with ``speed``, how fast it is now (~1.2 s to measure).

    ``python_loop_ms``: CPU time of a fixed pure-Python loop (40-180 ms on this VM, 73-79 ms in its
    fastest hour: it does not follow what a node costs); ``sleep_wake_us``: ``sleep_wake(1.0)``,
    which does (20 us at 15:32 on 12-24 with CPU per node at 1.8 %, 60 us at 14:48 with 3.6 %)."""
    out: dict = {"cores": os.cpu_count(), "load_avg": [round(x, 2) for x in os.getloadavg()],
                 "python": sys.version.split()[0]}
    for dist in ("numpy", "cyclonedds", "numba"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    if speed:
        c0 = time.process_time()
        for _ in range(20):
            sum(range(200_000))
        out["python_loop_ms"] = round(1e3 * (time.process_time() - c0), 1)
        out["sleep_wake_us"] = round(sleep_wake(1.0), 1)
    return out


def git_state(root: Path = HERE.parent) -> dict:
    """``{"commit": sha}`` of the tree the bench ran from, plus ``"dirty": True`` if it had changes;
    ``{"commit": None}`` outside a git checkout."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                             check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None}
    return {"commit": sha, "dirty": True} if status else {"commit": sha}


def command(argv: list[str] | None) -> str:
    """The command line as run: ``python bench/<file> ARGS`` (argv[0] relative to the repository)."""
    argv = list(sys.argv if argv is None else argv)
    if argv:
        p = Path(argv[0]).resolve()
        argv[0] = str(p.relative_to(HERE.parent)) if p.is_relative_to(HERE.parent) else argv[0]
    return " ".join(["python", *argv])


def record(name: str, result: dict, argv: list[str] | None = None, *, machine_figures: dict | None = None,
           note: str | None = None, directory: Path | None = None) -> dict | None:
    """Append one entry for bench ``name`` (``bench/results/<name>.jsonl``) and return it.

    ``result`` is the object the bench prints on its last line; ``machine_figures`` what the bench
    measured of the machine itself (merged over ``machine()``, which is then not re-measured for
    speed); ``note`` defaults to ``$TSQUAD_BENCH_NOTE``. Returns None when ``TSQUAD_BENCH_RECORD=0``."""
    if os.environ.get("TSQUAD_BENCH_RECORD", "1") == "0":
        return None
    mach = {**machine(speed=machine_figures is None), **(machine_figures or {})}
    entry = {"date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), **git_state(),
             "command": command(argv), "machine": mach}
    note = os.environ.get("TSQUAD_BENCH_NOTE") if note is None else note
    if note:
        entry["note"] = note
    entry["result"] = result
    d = Path(directory) if directory is not None else RESULTS_DIR
    d.mkdir(parents=True, exist_ok=True)
    with open(d / f"{name}.jsonl", "a", encoding="utf-8") as f:
        f.write(json.dumps(entry, ensure_ascii=False) + "\n")
    return entry


def entries(name: str, directory: Path | None = None) -> list[dict]:
    """Every entry of ``bench/results/<name>.jsonl``, oldest first (empty if there is none)."""
    p = (Path(directory) if directory is not None else RESULTS_DIR) / f"{name}.jsonl"
    if not p.exists():
        return []
    return [json.loads(line) for line in p.read_text(encoding="utf-8").splitlines() if line.strip()]


def emit(name: str, result: dict, argv: list[str] | None = None, **kw) -> None:
    """What every bench does last: record the result, then print it as JSON on the last line."""
    record(name, result, argv, **kw)
    print(json.dumps(result), flush=True)
