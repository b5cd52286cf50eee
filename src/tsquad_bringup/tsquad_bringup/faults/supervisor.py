"""Fault-aware supervision of the launcher's node processes: inject the faults, respawn, count crashes.

``tsquad launch`` calls ``Supervisor.poll(t_sim)`` on every turn of its flight loop:

* the faults whose sim time has come are applied (``faults.FaultSchedule``) — exactly at their
  step: the lock-step clock holds each fault time (``clock_node`` ``pause_at_s``) until the
  launcher has applied it and says so on ``/clock_resume``: SIGKILL a node or a
  vehicle's nodes, start them again, SIGSTOP/SIGCONT, or cut/heal a vehicle's link through the
  hosts object (``cut(host)``/``heal(host)``);
* a node a fault killed whose policy says ``respawn`` (``config/respawn.yaml``) is started again
  ``respawn_delay`` **sim** seconds later — unless its whole vehicle was killed, which stays gone
  until ``restart:quadK``. The clock holds at that step (and at a ``restart``) until the new
  process is up (its endpoints matched): start-up takes wall time that depends on the machine (seconds on a busy one),
  not on the vehicle, so the node is down for exactly ``respawn_delay`` of sim time, whatever
  the load (a lock-step simulation slows down instead of changing its result);
* any other exit is a **crash**: a node with respawn is started again ``respawn_delay`` wall
  seconds later (launch_ros's semantics, no hold: nobody planned it); a crash of a node without
  respawn ends the flight (exit code 1), as before;
* a restarted vehicle re-enters where it was last seen (its dynamics node gets
  ``initial_position``/``initial_yaw`` from the launcher's last odometry of it) and waits frozen
  for its controller's first command (``wait_for_command``).

Every process it ever started is in ``logs/pids_history.json``; ``restarts`` (per node) and
``crashes`` go to metrics.json.
"""
from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import replace

from .spec import Fault, FaultSchedule, LocalHosts

#: wall seconds the clock is held at most for a starting node
HOLD_TIMEOUT_S = 120.0
#: wall seconds after a node's first log line that it may take to report its endpoints matched before the
#: clock goes on anyway (a node whose peers are gone — its vehicle's plant killed — never matches them all)
UP_FALLBACK_S = 5.0


#: node kinds whose first lock-step answer waits for compiled code (``nodekit.announce_ready``)
LOADS_COMPILED = ("dynamics", "controller")


def _up(child) -> bool:
    """A (re)started node is up once it has logged that its essential endpoints are matched
    (``nodekit.MATCHED_MARK``: data flows between it and its peers from then on) and, for a plant or
    a controller, that its compiled code is loaded (``nodekit.READY_MARK``: it answers its first step
    at once; numba's load took 3 s after a respawn on a slow VM, and the clock dropped the vehicle
    from lock-step after 1 s), or ``UP_FALLBACK_S`` after its first record (the end of its
    constructor) without that."""
    from tsquad_msgs_py.nodekit import MATCHED_MARK, READY_MARK
    try:
        with open(child.log_path, "rb") as fh:
            fh.seek(getattr(child, "log_mark", 0))
            text = fh.read().decode(errors="replace")
    except OSError:
        return False
    if MATCHED_MARK in text and (READY_MARK in text or getattr(child.spec, "name", None) not in LOADS_COMPILED):
        return True
    if getattr(child, "up_at", None) is None and ("[INFO]" in text or "[WARN]" in text):
        child.up_at = time.monotonic()
    return getattr(child, "up_at", None) is not None and time.monotonic() - child.up_at >= UP_FALLBACK_S


class Supervisor:
    def __init__(self, flight, faults: list[Fault], hosts=None, child_factory=None):
        self.f = flight
        self.schedule = FaultSchedule(faults)
        self.hosts = hosts or LocalHosts()
        self.make_child = child_factory
        self.killed: set[int] = set()            # id(Child) of children a fault killed
        self.handled: set[int] = set()
        self.vehicle_down: set[int] = set()      # vehicles killed whole (no respawn)
        self.node_down: set[str] = set()         # fqns a fault took down and respawn will not bring back
        self.pending: list[tuple[float, object, str]] = []   # (wall due, spec, why)
        self.restarts: dict[str, int] = {}
        self.crashes: list[dict] = []
        self.applied: list[dict] = []            # every action: op, fault spec, target, t_s
        self.spawned: list[dict] = []            # every (re)spawn: fqn, t_s, why, pid
        #: respawns the faults imply, at sim time: (t_s, fqn); the clock pauses there too
        self.planned: list[tuple[float, str]] = sorted(self._planned_respawns(faults))
        self.holding: list = []                  # children the clock waits for (started, not yet up)
        self.hold_since = 0.0
        self._resume_pub = None
        self._paused_at = self.pause_times()
        if self._paused_at and flight.monitor is not None:   # matched long before the first pause
            from tsquad_msgs_py import msg as M
            self._resume_pub = flight.monitor.create_publisher(M.Clock, "/clock_resume", 10)

    def _planned_respawns(self, faults):
        for f in faults:
            if f.kind == "kill" and f.node is not None:
                spec = next((s for s in self.f.specs if s.fqn == f"{f.namespace}/{f.node}"), None)
                if spec is not None and spec.respawn:
                    yield round(f.at_s + spec.respawn_delay, 6), spec.fqn

    def pause_times(self) -> list[float]:
        """Sim times of the fault actions and planned respawns (the clock holds there until ``resume``)."""
        return sorted({round(a.t_s, 6) for a in self.schedule.pending} | {t for t, _ in self.planned})

    def _resume(self, t_sim: float) -> None:
        from tsquad_msgs_py import msg as M
        mon = self.f.monitor
        if mon is None:
            return
        if self._resume_pub is None:
            self._resume_pub = mon.create_publisher(M.Clock, "/clock_resume", 10)
        m = M.Clock()
        t = int(round(t_sim * 1e9))
        m.clock.sec, m.clock.nanosec = divmod(t, 1_000_000_000)
        self._resume_pub.publish(m)

    # --- helpers -----------------------------------------------------------------------------
    def _alive(self, fqn: str):
        for c in reversed(self.f.children):
            if c.spec.fqn == fqn and c.poll() is None:
                return c
        return None

    def _targets(self, fault: Fault) -> list[str]:
        ns = fault.namespace
        names = [s.fqn for s in self.f.specs if s.namespace == ns]
        return [f"{ns}/{fault.node}"] if fault.node else names

    def _spec(self, fqn: str):
        return next(s for s in self.f.specs if s.fqn == fqn)

    def _spawn(self, spec, why: str, t_sim: float, hold: bool = False) -> None:
        child = self.make_child(spec)
        self.f.children.append(child)
        if hold:
            self.holding.append(child)
            self.hold_since = time.monotonic()
        self.restarts[spec.fqn] = self.restarts.get(spec.fqn, 0) + 1
        self.spawned.append({"node": spec.fqn, "t_s": round(t_sim, 3), "why": why, "pid": child.pid})
        self.f.say(f"tsquad launch: t = {t_sim:.2f} s: {spec.fqn} started again ({why}), pid {child.pid}")
        self.write_pids()

    def _reentry_spec(self, spec):
        """A vehicle's dynamics node restarted where the launcher last saw the vehicle."""
        if spec.name != "dynamics":
            return spec
        k = int(spec.namespace[len("/quad"):])
        x = self.f.monitor.last_state(k) if self.f.monitor is not None else None
        if x is None:
            return spec
        params = dict(spec.params, initial_position=[float(x[6]), float(x[8]), float(x[10])],
                      initial_yaw=float(x[4]))
        return replace(spec, params=params)

    def write_pids(self) -> None:
        d = self.f.log_dir
        (d / "pids.json").write_text(json.dumps({c.spec.fqn: c.pid for c in self.f.children}, indent=1))
        (d / "pids_history.json").write_text(json.dumps([{"node": c.spec.fqn, "pid": c.pid}
                                                          for c in self.f.children], indent=1))

    # --- faults --------------------------------------------------------------------------------
    def _apply(self, op: str, fault: Fault, t_sim: float) -> None:
        self.applied.append({"op": op, "spec": fault.spec, "target": fault.target, "t_s": round(t_sim, 3)})
        self.f.say(f"tsquad launch: t = {t_sim:.2f} s: fault {fault.spec}: {op} {fault.target}")
        targets = self._targets(fault)
        if op == "kill":
            if fault.node is None:
                self.vehicle_down.add(fault.vehicle)
            self.pending = [p for p in self.pending if p[1].fqn not in targets]
            for fqn in targets:
                c = self._alive(fqn)
                if c is not None:
                    self.killed.add(id(c))
                    c.signal(signal.SIGCONT)
                    c.signal(signal.SIGKILL)
                self.node_down.add(fqn)          # respawned (if at all) by the plan, at sim time
        elif op == "restart":
            self.vehicle_down.discard(fault.vehicle)
            self.pending = [p for p in self.pending if p[1].fqn not in targets]
            for fqn in targets:
                self.node_down.discard(fqn)
                self.planned = [p for p in self.planned if p[1] != fqn]
                if self._alive(fqn) is None:
                    self._spawn(self._reentry_spec(self._spec(fqn)), f"fault {fault.spec}", t_sim, hold=True)
        elif op in ("stop", "cont"):
            c = self._alive(targets[0])
            if c is not None:
                c.signal(signal.SIGSTOP if op == "stop" else signal.SIGCONT)
        elif op == "cut":
            self.hosts.cut(f"quad{fault.vehicle}")
        elif op == "heal":
            self.hosts.heal(f"quad{fault.vehicle}")

    # --- the loop ------------------------------------------------------------------------------
    def poll(self, t_sim: float, clock=None) -> int | None:
        """Apply due faults, classify exits, respawn; an exit code when the flight must end."""
        due = self.schedule.due(t_sim)
        for a in due:
            self._apply(a.op, a.fault, a.t_s if abs(a.t_s - t_sim) < 0.0051 else t_sim)
        for t_r, fqn in [p for p in self.planned if p[0] <= t_sim + 1e-9]:
            self.planned.remove((t_r, fqn))
            if fqn in self.node_down and self._alive(fqn) is None:
                k = int(fqn.split("/")[1][len("quad"):])
                if k not in self.vehicle_down:
                    self.node_down.discard(fqn)
                    self._spawn(self._spec(fqn), "respawn", t_r, hold=True)
        self.holding = [c for c in self.holding if not _up(c) and c.poll() is None
                        and time.monotonic() - self.hold_since < HOLD_TIMEOUT_S]
        if not self.holding and (due or any(abs(t_sim - p) < 0.0051 for p in self._paused_at)):
            self._resume(t_sim)
        now = time.monotonic()
        for c in list(self.f.children):
            if c is clock or id(c) in self.handled or c.poll() is None:
                continue
            self.handled.add(id(c))
            fqn = c.spec.fqn
            expected = id(c) in self.killed
            if not expected:
                self.crashes.append({"node": fqn, "exit_code": c.poll(), "t_s": round(t_sim, 3)})
                print(f"\ntsquad launch: node {fqn} died (exit code {c.poll()}) at t = {t_sim:.2f} s, no fault "
                      f"caused it:\n{c.tail()}", file=sys.stderr)
            k = int(c.spec.namespace[len("/quad"):]) if c.spec.namespace.startswith("/quad") else None
            if not expected and c.spec.respawn and k not in self.vehicle_down and fqn not in self.node_down:
                self.pending.append((now + c.spec.respawn_delay, c.spec, "respawn"))
            elif not expected:
                return 1
        for item in [p for p in self.pending if p[0] <= now]:
            self.pending.remove(item)
            if self._alive(item[1].fqn) is None:
                self._spawn(item[1], item[2], t_sim)
        return None

    # --- what the launcher reports (graph.hooks.Supervision) -------------------------------------
    def metrics(self, graph, offline) -> dict:
        """The fault entries of metrics.json: measured (``report.fault_metrics_for``) when the flight
        had faults, restarts or crashes; empty ones otherwise."""
        if self.f.faults or self.restarts or self.crashes:
            from .report import fault_metrics_for
            return fault_metrics_for(self.f, graph, offline)
        return {"faults": [], "restarts": {}, "crashes": 0}

    def table(self, metrics: dict) -> str:
        """The faults as ``tsquad launch`` prints them (``report.fault_table``); "" without faults."""
        from .report import fault_table
        return fault_table(metrics) if self.f.faults else ""

    def report(self) -> dict:
        return {"restarts": dict(sorted(self.restarts.items())), "crashes": len(self.crashes),
                "crash_details": self.crashes, "fault_actions": self.applied, "respawns": self.spawned}
