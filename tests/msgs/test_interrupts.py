"""Stop signals never land inside a C call that runs Python code (tsquad_msgs_py.interrupts)."""
import os
import subprocess
import sys
import threading

import pytest

from tsquad_msgs_py import interrupts

HERE = os.path.dirname(os.path.abspath(__file__))


def probe(*args):
    return subprocess.run([sys.executable, os.path.join(HERE, "interrupt_probe.py"), *args],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.standalone_only
def test_sigterm_inside_a_take_stops_the_process_after_the_take():
    """The handler runs inside SampleInfo.__init__, called by Cyclone's C take: the take still
    returns and KeyboardInterrupt follows it (exit 0), instead of a crash (SIGSEGV: the probe's
    ``plain`` mode, the handler tsquad had before, run by hand)."""
    r = probe()
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    # raised by the section's end, after the C take returned; the handler did run inside it
    assert "KeyboardInterrupt from raise_pending ['__init__']" in r.stdout, r.stdout


def test_c_call_defers_the_interrupt_to_the_outermost_return():
    order = []

    def inner():
        interrupts.interrupt()          # a signal arriving in the middle: kept, not raised
        order.append("inner done")
        return 1

    def outer():
        r = interrupts.c_call(inner)
        order.append("outer done")      # still inside the outer section: still kept
        return r

    with pytest.raises(KeyboardInterrupt):
        interrupts.c_call(outer)
    assert order == ["inner done", "outer done"]
    assert interrupts.SECTION.depth == 0 and not interrupts.SECTION.pending
    assert interrupts.c_call(lambda: 7) == 7          # nothing pending any more
    with pytest.raises(KeyboardInterrupt):
        interrupts.interrupt()                        # outside a section: at once


def test_sigterm_inside_an_executor_take_stops_the_node_cleanly():
    """The same inside one spin of the runtime under test: on rclpy the handler runs inside the
    message's __init__ that take_message calls from C++, where the KeyboardInterrupt used to come
    out as pybind11's RuntimeError (a node exiting 1 with a traceback on SIGINT, seen in the rclpy
    fuzz run); on the standalone runtime inside SampleInfo.__init__."""
    r = probe("spin")
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    assert "KeyboardInterrupt from raise_pending ['__init__']" in r.stdout, r.stdout


def test_sigterm_inside_a_callback_stops_the_node_after_the_callback():
    """A node stops between callbacks, on both runtimes: the callback the signal landed in runs to
    its end, and the KeyboardInterrupt comes from the section's end, not from inside it."""
    r = probe("callback")
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    words = r.stdout.split()
    assert "KeyboardInterrupt from raise_pending ['on_msg']" in r.stdout, r.stdout
    assert int(words[-1]) >= 1, r.stdout       # the interrupted callback completed
    assert "Traceback" not in r.stderr, r.stderr[-2000:]


@pytest.mark.skipif(os.environ.get("TSQUAD_RUNTIME") != "rclpy", reason="rclpy's executor builds a Task "
                    "per callback; the standalone runtime's has none (TSQUAD_TEST_RUNTIME=rclpy runs this)")
def test_sigterm_inside_rclpys_task_init_leaves_no_half_built_task():
    """Seen in CI's rclpy fuzz run: the handler ran inside rclpy's Task.__init__, before the Future
    part existed, and the half-built Task's __del__ printed "AttributeError: 'Task' object has no
    attribute '_exception'" on the node's stderr. rclpy's spin_once now runs in a section."""
    r = probe("task")
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    assert "KeyboardInterrupt from raise_pending ['__init__']" in r.stdout, r.stdout
    assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]


def test_a_section_on_another_thread_does_not_hold_back_the_main_threads_stop():
    """Sections count per thread: a worker inside a take when the signal arrives neither delays
    the main thread's KeyboardInterrupt nor gets it raised in its own thread."""
    inside, release, raised = threading.Event(), threading.Event(), []

    def worker():
        try:
            interrupts.c_call(lambda: (inside.set(), release.wait(10)))
        except KeyboardInterrupt:
            raised.append("worker")

    t = threading.Thread(target=worker)
    t.start()
    assert inside.wait(10)
    try:
        with pytest.raises(KeyboardInterrupt):
            interrupts.interrupt()           # the main thread is in no section: at once
    finally:
        release.set()
        t.join(10)
    assert raised == [] and not interrupts.SECTION.pending
