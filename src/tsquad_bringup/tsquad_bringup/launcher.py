"""``tsquad launch``: the formation as a multi-process node graph.

One process per node (``python -m <module> --ros-args -r __ns:=/quadK -r __node:=...
--params-file config/...``), each in its own process group and with a parent-death
signal, so no child outlives the launcher (``graph.processes``).  Sequence:

1. start every vehicle's ``dynamics_node`` and ``controller_node``, the
   ``leader_node``, one ``formation_node`` per follower and the ``markers_node``,
   all on sim time (``use_sim_time:=true``);
2. wait — on DDS matching events, not sleeps — until every node is announced on the
   graph and every topic the launcher listens to has its publisher;
3. start ``clock_node`` (lock-step ``/clock``), which itself waits for all of its
   /clock readers and command publishers, then flies ``duration`` s of sim time;
4. record every odom/reference/command (and optionally MCAP), print a progress line;
5. stop every child (SIGINT, then SIGTERM, then SIGKILL), write ``metrics.json``
   (the formation metrics of the graph's flight, ``agreement`` with the offline
   simulation of the graph, timing) and plots.

This module puts the three parts of bringup together: the graph run (``graph``: ``prepare``, then
the stages of ``graph.stages`` and ``graph.collect``), the hosts and the clock (``net``:
``net.hosts.NetSession``, the wall-clock flight stage instead of 3 and the drain with ``--clock
wall`` / ``--hosts netns``; docs/network.md) and the faults (``faults``: ``--fault``/``--faults``,
docs/faults.md; ``faults.supervisor.Supervisor`` applies them during step 4 on the lock-step
clock, respawns nodes by their policy and counts crashes; ``partition`` faults go to the hosts).
The graph run reaches the other two only through the hook objects it is given (``graph.hooks``).

Exit codes: 0 success, 1 a node failed (died without a fault or respawn, bad parameter, graph
never came up), 2 bad input (a malformed fault included), 130 interrupted (Ctrl-C / SIGTERM).
"""
from __future__ import annotations

import signal
import sys

from tsquad_msgs_py import interrupts

from .faults.report import partitions_of, prepare_faults
from .faults.supervisor import Supervisor
from .graph import stages
from .graph.collect import collect
from .graph.flight import EXIT_INTERRUPTED, EXIT_NODE_FAILED, EXIT_OK, Flight, LaunchError, LaunchOptions
from .graph.prepare import prepare
from .graph.processes import scoped_environ, stop_all
from .net.hosts import HostsError, attach

__all__ = ["LaunchOptions", "run_launch"]


def run_launch(options: LaunchOptions) -> int:
    """Fly ``options.scenario`` as a node graph (module doc); returns the exit code.

    The launcher's own process runs with ``Flight.own_env`` in its environment (the runtime its
    messages bind to, the DDS configuration) for this call only: a caller's environment is as it was
    afterwards, so a later ``init()`` in the same process is not steered to the launch's runtime."""
    try:
        flight = prepare(options)
        _attach_hooks(flight, options)
    except LaunchError as exc:
        print(f"tsquad launch: {exc}", file=sys.stderr)
        return exc.code
    with scoped_environ(flight.own_env):
        code = _run(flight, options)
    if flight.supervisor is not None:
        flight.supervisor.write_pids()
    leftovers = [c.spec.fqn for c in flight.children if c.poll() is None]
    if leftovers:
        print(f"tsquad launch: could not stop {leftovers}", file=sys.stderr)
    if code != EXIT_OK or flight.monitor is None:
        return code
    collect(flight)
    return EXIT_OK


def _attach_hooks(flight: Flight, o: LaunchOptions) -> None:
    """The hosts (``flight.net``) and the checked faults (``flight.faults``); LaunchError on bad input."""
    try:
        partitions = list(o.partitions or []) + partitions_of(o.faults, o.faults_files)
    except ValueError as exc:
        raise LaunchError(str(exc)) from None
    attach(flight, o.hosts, o.clock, o.links, partitions)
    prepare_faults(flight, o.faults, o.faults_files, flight.net)


def _run(flight: Flight, o: LaunchOptions) -> int:
    """Hosts up, runtime up, nodes up, fly, every node stopped and the hosts removed: the exit code.
    SIGTERM and (after the runtime's init) SIGINT stop every node, as Ctrl-C must."""
    from tsquad_msgs_py import runtime as rt

    def on_term(signum, frame):
        interrupts.interrupt()      # KeyboardInterrupt, but never inside a take (tsquad_msgs_py.interrupts)

    old_term = signal.signal(signal.SIGTERM, on_term)
    old_int = None
    recorder = None
    try:
        flight.net.start()          # netns: the hosts, the shapers, the launcher into the ground host
        rt.init(["tsquad-launch", "--ros-args", "-p", f"use_sim_time:={'false' if flight.net.wall else 'true'}"],
                runtime=flight.runtime)
        # after init: rclpy installs its own SIGINT handler, which shuts its context down quietly
        # instead of raising, and the launcher would fly on and exit 0; Ctrl-C must stop every node
        old_int = signal.signal(signal.SIGINT, on_term)
        if o.record:
            from .graph.recorder import McapRecorder
            recorder = McapRecorder(o.record)
        return _fly(flight, o, recorder)
    except KeyboardInterrupt:
        print("\ntsquad launch: interrupted, stopping every node", file=sys.stderr)
        return EXIT_INTERRUPTED
    except HostsError as exc:
        print(f"tsquad launch: {exc}", file=sys.stderr)
        return EXIT_NODE_FAILED
    finally:
        stop_all(flight.children)
        signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        if recorder is not None:
            recorder.close()
        if rt.ok():
            if flight.monitor is not None:
                flight.monitor.destroy_node()
            rt.shutdown()
        flight.net.close()          # netns: back to the launcher's namespace, every host removed


def _fly(flight: Flight, o: LaunchOptions, recorder) -> int:
    """Spawn the nodes under the fault supervisor, wait for the graph, fly on the hosts' clock."""
    stages.spawn(flight, recorder)
    flight.supervisor = Supervisor(flight, flight.faults, flight.hosts, stages.respawner(flight))
    code = stages.discover(flight, o.discovery_timeout)
    if code == EXIT_OK:
        code = flight.net.fly() if flight.net.wall else stages.fly(flight, o.real_time_factor)
    if code == EXIT_OK and not flight.net.wall:
        stages.drain(flight)
    return code
