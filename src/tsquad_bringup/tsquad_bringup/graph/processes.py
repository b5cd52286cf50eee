"""The node processes of a graph run: their environment, start, stop and CPU figures.

One process per ``fleet.NodeSpec`` (``python -m <module> --ros-args ...``), each in its own
process group and with a parent-death signal (``TSQUAD_PDEATHSIG``), so no child outlives the
launcher; its output goes to ``logs/<fqn>.log``.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import time
from pathlib import Path

from .fleet import NodeSpec

#: the thread-count variables of numpy's BLAS builds (OpenBLAS, OpenMP, MKL)
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def child_env(runtime: str, base=None) -> dict:
    """The environment of a node process on ``runtime``: ``base`` (default ``os.environ``) with the
    packaged loopback DDS configuration unless one is set, the runtime choice, the parent-death
    signal, unbuffered output and one BLAS thread unless the user chose otherwise."""
    from tsquad_msgs_py import LOOPBACK_CONFIG
    env = dict(os.environ if base is None else base)
    if not env.get("CYCLONEDDS_URI", "").strip():
        env["CYCLONEDDS_URI"] = "file://" + LOOPBACK_CONFIG      # DDS stays on this machine
    env["TSQUAD_RUNTIME"] = runtime
    env["TSQUAD_PDEATHSIG"] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    # one BLAS thread per node process unless the user chose otherwise: a node's linear algebra is
    # 12 x 12, and OpenBLAS's worker pool cost 0.13 s of CPU at numpy's import in each of a fleet's
    # processes (a 41-vehicle start: ~6 s of CPU), and could spin beside a SCHED_FIFO control loop
    for var in BLAS_THREAD_VARS:
        env.setdefault(var, "1")
    return env


@contextlib.contextmanager
def scoped_environ(overrides: dict):
    """``os.environ`` with ``overrides`` for the ``with`` block; afterwards every variable is as it
    was before the block (also those the block itself changed: the hosts' DDS configuration), so a
    caller's later ``init()`` in the same process is not steered by a finished launch."""
    before = dict(os.environ)
    os.environ.update(overrides)
    try:
        yield
    finally:
        for key in [k for k in os.environ if k not in before]:
            del os.environ[key]
        for key, value in before.items():
            if os.environ.get(key) != value:
                os.environ[key] = value


class Child:
    """One node process, its output appended to ``log_dir/<fqn>.log``."""

    def __init__(self, spec: NodeSpec, env: dict, log_dir: Path, argv: list | None = None, append: bool = False):
        self.spec = spec
        self.log_path = log_dir / (spec.fqn.strip("/").replace("/", "_") + ".log")
        self._log = open(self.log_path, "ab" if append else "wb")
        if append:                  # a respawned node writes on in the same log
            self._log.write(f"--- started again at {time.strftime('%H:%M:%S')} ---\n".encode())
            self._log.flush()
        self.log_mark = self._log.tell()
        self.proc = subprocess.Popen(argv or spec.argv(), env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self.started = time.monotonic()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self):
        return self.proc.poll()

    def signal(self, sig) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def tail(self, lines: int = 12) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join("    " + t for t in text[-lines:])

    def close(self):
        self._log.close()


def stop_all(children: list[Child], grace_int: float = 3.0, grace_term: float = 2.0) -> None:
    """SIGINT → (grace) → SIGTERM → (grace) → SIGKILL, every child in its own process group
    (a stopped one is continued first, so it can hear them)."""
    for c in children:
        c.signal(signal.SIGCONT)
    for sig, grace in ((signal.SIGINT, grace_int), (signal.SIGTERM, grace_term), (signal.SIGKILL, 5.0)):
        alive = [c for c in children if c.poll() is None]
        if not alive:
            break
        for c in alive:
            c.signal(sig)
        deadline = time.monotonic() + grace
        for c in alive:
            try:
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for c in children:
        c.close()


def write_pids(log_dir: Path, children) -> None:
    """logs/pids.json: {node: pid} of every child (for tests and for humans chasing a process)."""
    (log_dir / "pids.json").write_text(json.dumps({c.spec.fqn: c.pid for c in children}, indent=1))


def cpu_seconds(pid: int, missing: float = 0.0) -> float:
    """User + system CPU seconds of a process (Linux /proc; ``missing`` for a process that is gone
    or elsewhere). The launcher's CPU figures and bench/graph.py's start-up CPU use it."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            parts = f.read().rsplit(")", 1)[1].split()
        return (int(parts[11]) + int(parts[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return missing
