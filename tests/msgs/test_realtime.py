"""SCHED_FIFO for a node process (tsquad_msgs_py.realtime, nodekit.take_thread_priority).

Each case runs in a child process: the pytest process's own scheduling is never touched."""
import os
import subprocess
import sys

import pytest
from test_state_log import Log  # a logger that keeps its lines

from tsquad_msgs_py import realtime

pytestmark = pytest.mark.skipif(not realtime.fifo_available() or not os.path.isdir("/proc/self/task"),
                                reason="SCHED_FIFO and /proc/self/task are Linux's")

CHILD = """
import json, os, resource, sys, threading
from tsquad_msgs_py import realtime
if {drop}:            # an unprivileged user without real-time priorities
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    if os.geteuid() == 0:
        os.setgid(65534); os.setuid(65534)
started, stop = threading.Event(), threading.Event()
other = {{}}
def worker():                                   # stands for the DDS library's receive thread
    other["tid"] = threading.get_native_id(); started.set(); stop.wait()
threading.Thread(target=worker, daemon=True).start(); started.wait()
why = realtime.set_fifo({prio})
later = {{}}
def late():                                      # a thread started afterwards inherits it
    later["policy"] = realtime.current_policy(threading.get_native_id())
t = threading.Thread(target=late); t.start(); t.join()
print(json.dumps(dict(why=why, main=realtime.current_policy(0), other=realtime.current_policy(other["tid"]),
                      later=later["policy"], prio=os.sched_getparam(0).sched_priority)))
stop.set()
"""


def _child(prio: int, drop: bool) -> dict:
    import json
    r = subprocess.run([sys.executable, "-c", CHILD.format(prio=prio, drop=drop)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def _permitted() -> bool:
    r = subprocess.run(["chrt", "-f", "1", "true"], capture_output=True) if os.path.exists("/usr/bin/chrt") else None
    return r is not None and r.returncode == 0


def test_every_thread_of_the_process_runs_fifo_or_none_does_and_it_says_why():
    got = _child(37, drop=False)
    if got["why"] is None:
        # all of them: the caller, a thread that already ran (the DDS receive thread's case) and one
        # started afterwards, at the asked priority
        assert (got["main"], got["other"], got["later"], got["prio"]) == ("fifo", "fifo", "fifo", 37)
    else:
        assert "not permitted" in got["why"] and (got["main"], got["other"], got["later"]) == ("other",) * 3
    if _permitted():
        assert got["why"] is None, got


def test_refused_without_privilege_names_what_to_change_and_leaves_the_threads_alone():
    got = _child(50, drop=True)
    assert got["why"] is not None and "rtprio limit >= 50" in got["why"] and "CAP_SYS_NICE" in got["why"]
    assert (got["main"], got["other"], got["later"], got["prio"]) == ("other", "other", "other", 0)


@pytest.mark.parametrize("prio", [0, 100, -1])
def test_a_priority_outside_1_to_99_is_refused_by_name(prio):
    with pytest.raises(ValueError, match="priority: must be 1-99"):
        realtime.set_fifo(prio)


class _Node:
    def __init__(self):
        self.log = Log()

    def get_logger(self):
        return self.log


def test_a_node_built_outside_a_node_executable_leaves_its_host_process_alone():
    from tsquad_msgs_py import nodekit
    assert nodekit._NODE_PROCESS is False          # pytest is no node executable
    node = _Node()
    nodekit.take_thread_priority(node, 50)
    assert node.log.lines == [] and realtime.current_policy(0) == "other"


NODE_PROCESS = """
import json
from tsquad_msgs_py import nodekit, realtime
class L:
    def __init__(self): self.lines = []
    def info(self, m): self.lines.append(m)
    warning = info
class N:
    def __init__(self): self.log = L()
    def get_logger(self): return self.log
nodekit._NODE_PROCESS = True                     # what run_node / spin_composed set
a, b = N(), N()
nodekit.take_thread_priority(a, 20)              # a plant, then its controller in the same process
nodekit.take_thread_priority(b, 20)
print(json.dumps(dict(a=a.log.lines, b=b.log.lines, policy=realtime.current_policy(0))))
"""


def test_a_composed_process_takes_the_priority_once_and_says_so_once():
    import json
    r = subprocess.run([sys.executable, "-c", NODE_PROCESS], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(got["a"]) == 1 and got["b"] == [] and got["a"][0].startswith("thread_priority 20: ")
    assert ("under SCHED_FIFO" in got["a"][0]) == (got["policy"] == "fifo")


@pytest.mark.parametrize("value", ["100", "-1", "50.0", "fifty"])
def test_thread_priority_outside_0_to_99_stops_the_node_naming_the_parameter(value):
    """-p thread_priority:=V outside its integer range 0..99 (or not an integer): refused at declaration,
    a ConfigError naming the parameter (and, for a value out of range, the node and where it came from)."""
    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.param_spec import THREAD_PRIORITY
    from tsquad_msgs_py.param_table import declare_table
    from tsquad_msgs_py.params_file import ConfigError
    rt.init(["prog", "--ros-args", "-p", f"thread_priority:={value}"])
    try:
        with pytest.raises(ConfigError, match="thread_priority") as ei:
            declare_table(rt.Node("controller", namespace="/quad1"), [THREAD_PRIORITY])
        if value in ("100", "-1"):
            assert "command line -p" in str(ei.value) and "/quad1/controller" in str(ei.value)
            assert "Min: 0, Max: 99" in str(ei.value)                     # rclpy's wording of the range
    finally:
        rt.shutdown()
    for ok in (0, 99):
        rt.init(["prog", "--ros-args", "-p", f"thread_priority:={ok}"])
        try:
            node = rt.Node("controller", namespace="/quad1")
            assert declare_table(node, [THREAD_PRIORITY]) == {"thread_priority": ok}
        finally:
            rt.shutdown()
