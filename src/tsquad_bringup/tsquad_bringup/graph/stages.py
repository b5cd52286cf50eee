"""The stages of a lock-step graph run, each on the ``Flight``: ``spawn`` the launcher's monitor and
the node processes, ``discover`` (wait on DDS matching events until the graph is up), ``fly`` (the
lock-step clock, the progress line, the fault supervisor's turns) and ``drain`` (the last samples).

The order and what surrounds them (hosts, signals, the runtime) is the launcher's
(``tsquad_bringup.launcher``); the wall-clock flight stage is the hosts' (``net.wallclock``).
"""
from __future__ import annotations

import sys
import time

from .fleet import clock_readers, clock_spec, layout_advice, lockstep_references
from .flight import EXIT_NODE_FAILED, EXIT_OK, Flight
from .processes import Child, cpu_seconds, write_pids
from .progress import Progress


def spawn(f: Flight, recorder) -> None:
    """The launcher's own monitor node (recording to ``recorder`` if any), then one process per node spec."""
    from tsquad_msgs_py import runtime as rt

    from .monitor import GraphMonitor
    f.t_wall0 = time.monotonic()
    f.monitor = GraphMonitor(f.sc.n_vehicles, recorder, records=(f.records or {}).get("state_record"),
                             reference_records=(f.records or {}).get("reference_record"))
    f.executor = rt.SingleThreadedExecutor()
    f.executor.add_node(f.monitor)
    for s in f.specs:
        f.children.append(Child(s, f.net.env(s, f.env), f.log_dir, f.net.argv(s)))
    write_pids(f.log_dir, f.children)
    f.say(f"tsquad launch: {f.sc.name} ({f.sc.n} followers), ops {f.ops}, {f.duration:g} s, runtime {f.runtime}: "
          f"{len(f.children)} node processes (logs in {f.log_dir})")


def respawner(f: Flight):
    """How the supervisor starts a node again: its process on its host, writing on in its log."""
    return lambda spec: Child(spec, f.net.env(spec, f.env), f.log_dir, f.net.argv(spec), append=True)


def discover(f: Flight, timeout: float) -> int:
    """Wait, on DDS matching events, until every node's topics are matched; EXIT_NODE_FAILED if not."""
    def dead():
        return [c for c in f.children if c.poll() is not None]

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if dead():
            break
        f.executor.spin_once(timeout_sec=0.05)
        f.monitor.drain()
        # Every node publishes a topic the launcher checks (odom, reference, cmd_wrench, /markers),
        # so matched publishers prove every node is up. Node names from ros_discovery_info are a
        # second, weaker check: the standalone runtime's reader can lose a participant's
        # announcement when another process announces many entities at once (see docs/graph.md).
        if f.monitor.wait_publishers(0.05) and f.monitor.all_commanders_present():
            present = set(f.monitor.get_node_names_and_namespaces())
            if not f.expected <= present:
                f.say(f"tsquad launch: note: {sorted(f.expected - present)} not (yet) in ros_discovery_info, "
                      "but their topics are matched")
            f.discovery_s = time.monotonic() - f.t_wall0
            f.say(f"tsquad launch: all {len(f.expected)} nodes discovered in {f.discovery_s:.1f} s; starting the clock")
            return EXIT_OK
    _not_up(f, dead(), timeout)
    return EXIT_NODE_FAILED


def _not_up(f: Flight, dead: list, timeout: float) -> None:
    """Say why the graph did not come up: the nodes that died, or what is missing and what to try."""
    if dead:
        for c in dead:
            print(f"tsquad launch: node {c.spec.fqn} exited with code {c.poll()} during start-up:\n"
                  f"{c.tail()}", file=sys.stderr)
        return
    missing = f.expected - set(f.monitor.get_node_names_and_namespaces())
    advice = layout_advice(f.sc.n_vehicles, f.composition or "none") or (
        "if the machine is busy, retry when it is quieter, or use --composition split (one process per core)")
    print(f"tsquad launch: the graph did not come up within {timeout:g} s "
          f"(missing: {sorted(missing) or 'publishers'}); {len(f.children)} processes in layout "
          f"'{f.composition}': {advice}", file=sys.stderr)


def start_clock(f: Flight, real_time_factor: float | None) -> None:
    """Start the lock-step clock node: every input a node reads at its tick (the references too)
    was published before that step, and it holds at each fault time until the launcher applied it."""
    from .metrics import load_rates
    spec = clock_spec(f.sc, f.cfg, f.duration, clock_readers(f.specs), real_time_factor,
                      references=lockstep_references(f.sc, load_rates(f.cfg, f.specs)))
    if f.supervisor.pause_times():
        spec.params["pause_at_s"] = f.supervisor.pause_times()
    f.clock = Child(spec, f.env, f.log_dir)
    f.children.append(f.clock)
    write_pids(f.log_dir, f.children)


def fly(f: Flight, real_time_factor: float | None) -> int:
    """Start the clock and spin until it has flown the duration; EXIT_NODE_FAILED if a node dies.

    The flight's wall time runs from the first step the launcher sees to the final one: the clock
    process's exit after its last step (0.2 s at 8 vehicles, 3 s at 16 on a loaded VM) is not flight."""
    start_clock(f, real_time_factor)
    prog = Progress(f.duration, sys.stderr)
    meter = _FlightMeter(f)
    final = f.duration - 0.5 / f.monitor.rate_hz if f.duration and f.duration > 0 else float("inf")
    code = EXIT_OK
    while True:
        f.executor.spin_once(timeout_sec=0.05)
        f.monitor.drain()
        t_sim = f.monitor.sim_time()
        if f.supervisor.poll(t_sim, f.clock) is not None:     # faults, respawns; a crash without respawn
            code = EXIT_NODE_FAILED
            break
        meter.step(t_sim, final)
        if not f.quiet and meter.t_fly0 is not None:
            # the measure of metrics.json's real_time_factor: sim and wall time from the first step seen
            prog.show(t_sim, meter.rtf(t_sim), f.monitor.status)
        rc = f.clock.poll()
        if rc is not None:
            if rc != 0:
                print(f"\ntsquad launch: the clock stopped with code {rc}:\n{f.clock.tail()}", file=sys.stderr)
                code = EXIT_NODE_FAILED
            break
    meter.finish()
    if not f.quiet:
        prog.show(f.monitor.sim_time(), f.sim_flown / max(f.wall_fly, 1e-9), f.monitor.status(), force=True)
        prog.done()
    return code


class _FlightMeter:
    """Wall time, sim time and every node process's CPU seconds between the first step the launcher
    sees and the final one (or where the flight stopped); ``finish`` writes them to the flight."""

    def __init__(self, f: Flight):
        self.f = f
        self.t_fly0 = self.t_end = None
        self.sim0 = self.sim_end = 0.0
        self.cpu0, self.cpu_end = {}, {}

    def step(self, t_sim: float, final: float) -> None:
        if t_sim > 0 and self.t_fly0 is None:
            self.t_fly0, self.sim0 = time.monotonic(), t_sim
            self.cpu0 = {c.pid: cpu_seconds(c.pid) for c in self.f.children}
        if self.t_end is None and self.t_fly0 is not None and t_sim >= final:
            self.t_end, self.sim_end = time.monotonic(), t_sim
            self.cpu_end = self._cpu_now()

    def rtf(self, t_sim: float) -> float:
        wall = time.monotonic() - self.t_fly0
        return (t_sim - self.sim0) / wall if wall > 0 else 0.0

    def _cpu_now(self) -> dict:
        """CPU seconds now of every node process that was up at the first step (pid -> s; the lock-step
        clock's own is left out, as it was when it had exited before the figures were taken)."""
        f = self.f
        return {c.pid: cpu_seconds(c.pid) for c in f.children
                if c.pid in self.cpu0 and c is not f.clock and c.poll() is None}

    def finish(self) -> None:
        f = self.f
        if self.t_end is None:           # stopped before the final step: the flight ends here
            self.t_end, self.sim_end = time.monotonic(), f.monitor.sim_time()
            self.cpu_end = self._cpu_now()
        f.wall_fly = self.t_end - (self.t_fly0 if self.t_fly0 is not None else self.t_end)
        f.sim_flown = max(0.0, self.sim_end - self.sim0)
        if self.t_fly0 is not None:
            f.cpu_pct = {c.spec.fqn: round(100.0 * (self.cpu_end[c.pid] - self.cpu0[c.pid]) / max(f.wall_fly, 1e-9), 2)
                         for c in f.children if c.pid in self.cpu_end}


def drain(f: Flight, timeout: float = 10.0, cap: float = 300.0, clock=time.monotonic) -> None:
    """Spin until every topic's final sample of the flight has arrived (odometry of the last tick
    and, when recording, the command answering it); names what did not. It waits while the samples
    keep coming, ``timeout`` s at most without a new one and ``cap`` s in all: a launcher behind a
    loaded graph catches up from its KEEP_ALL readers once the clock has stopped (rclpy, recording,
    CI's ROS 2 stage: 0.5 s of sim time behind at the final step)."""
    if f.monitor.records is not None:
        return          # measured from the nodes' records, complete once the nodes have exited
    last_k = int(round(f.duration * f.monitor.rate_hz))
    now = clock()
    end, quiet_end = now + cap, now + timeout
    # a vehicle a fault left down has no final sample to wait for
    up = {c.spec.fqn for c in f.children if c.poll() is None}
    gone = tuple(f"{s.namespace}/" for s in f.specs if s.name == "dynamics" and s.fqn not in up)

    def missing_final():
        return [m for m in f.monitor.missing_final(last_k) if not (gone and m.startswith(gone))]
    missing, seen = missing_final(), f.monitor.progress()
    while missing and clock() < min(end, quiet_end):
        f.executor.spin_once(timeout_sec=0.05)
        f.monitor.drain()
        missing, now_seen = missing_final(), f.monitor.progress()
        if now_seen != seen:
            seen, quiet_end = now_seen, clock() + timeout
    f.recording_missing = missing
    if missing:
        print(f"tsquad launch: warning: the final sample (tick {last_k}) of {missing} did not arrive "
              f"(nothing new for {timeout:g} s, or {cap:g} s in all)", file=sys.stderr)
