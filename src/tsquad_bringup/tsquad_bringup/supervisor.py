"""Fault-aware supervision of the launcher's node processes: inject the faults, respawn, count crashes.

``tsquad launch`` calls ``Supervisor.poll(t_sim)`` on every turn of its flight loop:

* the faults whose sim time has come are applied (``faults.FaultSchedule``): SIGKILL a node or a
  vehicle's nodes, start them again, SIGSTOP/SIGCONT, or cut/heal a vehicle's link through the
  hosts object (``cut(host)``/``heal(host)``);
* a node that exited is classified: by a fault (expected) or not (a **crash**). A node whose
  policy says ``respawn`` (``config/respawn.yaml``) is started again ``respawn_delay`` s later —
  unless its whole vehicle was killed, which stays gone until ``restart:quadK``; a crash of a
  node without respawn ends the flight (exit code 1), as before;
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

from .faults import Fault, FaultSchedule, LocalHosts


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

    def _spawn(self, spec, why: str, t_sim: float) -> None:
        child = self.make_child(spec)
        self.f.children.append(child)
        self.restarts[spec.fqn] = self.restarts.get(spec.fqn, 0) + 1
        self.spawned.append({"node": spec.fqn, "t_s": round(t_sim, 3), "why": why, "pid": child.pid})
        self.f.say(f"tsquad launch: t = {t_sim:.2f} s: {spec.fqn} started again ({why}), pid {child.pid}")
        self.write_pids()

    def _reentry_spec(self, spec):
        """A vehicle's dynamics node restarted where the launcher last saw the vehicle."""
        if spec.name != "dynamics":
            return spec
        k = int(spec.namespace[len("/quad"):])
        odom = self.f.monitor.odom[k] if self.f.monitor is not None else {}
        if not odom:
            return spec
        x = odom[max(odom)]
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
                if fault.node is None or not self._spec(fqn).respawn:
                    self.node_down.add(fqn)
        elif op == "restart":
            self.vehicle_down.discard(fault.vehicle)
            self.pending = [p for p in self.pending if p[1].fqn not in targets]
            for fqn in targets:
                self.node_down.discard(fqn)
                if self._alive(fqn) is None:
                    self._spawn(self._reentry_spec(self._spec(fqn)), f"fault {fault.spec}", t_sim)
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
        for a in self.schedule.due(t_sim):
            self._apply(a.op, a.fault, t_sim)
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
            if c.spec.respawn and k not in self.vehicle_down and fqn not in self.node_down:
                self.pending.append((now + c.spec.respawn_delay, c.spec, "respawn"))
            elif not expected:
                return 1
        for item in [p for p in self.pending if p[0] <= now]:
            self.pending.remove(item)
            if self._alive(item[1].fqn) is None:
                self._spawn(item[1], item[2], t_sim)
        return None

    def report(self) -> dict:
        return {"restarts": dict(sorted(self.restarts.items())), "crashes": len(self.crashes),
                "crash_details": self.crashes, "fault_actions": self.applied, "respawns": self.spawned}
