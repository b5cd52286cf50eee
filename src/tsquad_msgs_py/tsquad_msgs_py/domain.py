"""A ROS_DOMAIN_ID no other tsquad run on this machine is using, claimed with a lock file.

``claim_domain(first, last)`` tries domains ``first..last`` in order and takes the first whose
lock file (``$TMPDIR/tsquad-domain-<id>.lock``) it can ``flock`` exclusively without waiting.
The lock is held by this process until it exits — however it exits, SIGKILL included, since
the kernel drops an flock with its last file descriptor — so two concurrent test runs or
benchmarks never share a domain, and the choice is deterministic: the lowest free one. Child
processes inherit the domain through ``ROS_DOMAIN_ID``; they need no lock of their own.
"""
from __future__ import annotations

import os
import tempfile

_held: dict[int, int] = {}


def claim_domain(first: int = 1, last: int = 200) -> int:
    """Claim and return the lowest free domain id in ``[first, last]`` (RuntimeError if none)."""
    import fcntl
    for d in range(int(first), int(last) + 1):
        if d in _held:
            return d
        path = os.path.join(tempfile.gettempdir(), f"tsquad-domain-{d}.lock")
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        _held[d] = fd
        return d
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {first}..{last}: every lock in {tempfile.gettempdir()} is held")


def claim_into_environment(first: int = 1, last: int = 200) -> int:
    """Claim a domain and export it as ``ROS_DOMAIN_ID`` for this process and its children."""
    d = claim_domain(first, last)
    os.environ["ROS_DOMAIN_ID"] = str(d)
    return d
