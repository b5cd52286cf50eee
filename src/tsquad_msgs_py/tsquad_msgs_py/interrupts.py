"""SIGINT/SIGTERM as KeyboardInterrupt, never raised inside a C call that runs Python code.

Every tsquad process stops on SIGINT or SIGTERM by raising KeyboardInterrupt in its main thread
(``nodekit.install_signal_handlers``; the launcher's own handler). Python runs a signal's handler
at the next bytecode of the main thread, and that can be *inside* a C function that calls back
into Python. Cyclone's ``ddspy_take`` is one: it builds a ``SampleInfo`` (a Python dataclass) per
sample, and when its ``__init__`` raises, the C code uses the NULL it got back and the process
dies of SIGSEGV instead of stopping (seen: the launcher exited -11 on SIGTERM, one run in three of
``tests/graph/test_netns.py``'s SIGTERM test; ``tests/msgs/test_interrupts.py`` triggers it on
purpose).

Executor machinery has the same exposure: rclpy's ``Task.__init__`` interrupted before its
Future part exists leaves a half-built Task whose ``__del__`` prints a traceback. So both
runtimes' executors run their callbacks in a section too (``rclpy_backend``'s ``spin_once``,
``standalone.executor``): a node stops between callbacks, never half-way through one.

The handlers here therefore raise only outside :func:`c_call` sections. A signal inside one is kept and
raised when the outermost section ends: the stop is at most one C call late, and the process still
stops. Sections are counted per thread: a handler runs in the main thread, so only the main
thread's sections hold its interrupt back, and only the main thread raises it. No ROS import.
"""
from __future__ import annotations

import signal
import threading


class _Section(threading.local):
    """How deep this thread is in :func:`c_call` sections, and whether a stop is pending for it."""

    def __init__(self):
        self.depth = 0
        self.pending = False


#: the section counter (one per thread; signal handlers run in the main thread only)
SECTION = _Section()


def interrupt(signum=None, frame=None) -> None:
    """The handler: KeyboardInterrupt now, or when the current :func:`c_call` section ends."""
    if SECTION.depth:
        SECTION.pending = True
        return
    raise KeyboardInterrupt


def raise_pending() -> None:
    """Raise the KeyboardInterrupt a signal asked for inside a section (call after leaving one)."""
    if SECTION.pending and not SECTION.depth:
        SECTION.pending = False
        raise KeyboardInterrupt


def c_call(fn, *args):
    """``fn(*args)`` with a signal's KeyboardInterrupt deferred to its return.

    For the C functions that call Python code (``ddspy_take``, ``ddspy_take_endpoint``, the topic
    creation that runs the type's key machine); the hot take path of
    ``standalone.pubsub.Subscription`` inlines the same few lines."""
    s = SECTION
    s.depth += 1
    try:
        return fn(*args)
    finally:
        s.depth -= 1
        if s.pending:
            raise_pending()


def install(signals=(signal.SIGINT, signal.SIGTERM)) -> None:
    """:func:`interrupt` as the handler of ``signals`` (main thread only; elsewhere a no-op)."""
    for sig in signals:
        try:
            signal.signal(sig, interrupt)
        except ValueError:          # not the main thread
            pass
