"""Fault injection for ``tsquad launch``: the ``--fault``/``--faults`` specs, checked, and their schedule.

Spec: ``KIND:TARGET@T[+D]`` — T and D in sim (flight) seconds, an optional ``s`` suffix:

* ``kill:quadK/NODE@T``   SIGKILL one node (``dynamics``, ``controller``, ``leader``, ``formation``);
* ``kill:quadK@T``        the whole vehicle (all its nodes) is gone;
* ``restart:quadK[/NODE]@T`` bring it (back) up; a restarted vehicle re-enters where it was last seen;
* ``stop:quadK/NODE@T+D`` SIGSTOP for D s, then SIGCONT (a frozen process that floods its backlog);
* ``partition:quadK@T+D`` cut the vehicle's link for D s (needs hosts that can: ``--hosts netns``).

``--faults FILE.yaml`` holds the same entries: ``faults: [kill:quad2@15s, {kind: stop, target:
quad1/controller, at_s: 10, duration_s: 2}, ...]``. No ROS import: the launcher turns the schedule
into signals (``launcher``); a bad spec raises :class:`FaultSpecError` naming it (exit code 2).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

KINDS = ("kill", "restart", "stop", "partition")
#: node names a fault may target (the fleet description's names)
NODE_NAMES = ("dynamics", "controller", "leader", "formation")
_SPEC = re.compile(r"^(?P<kind>[a-z]+):(?P<target>[^@\s]+)@(?P<at>[^+\s]+)(?:\+(?P<dur>\S+))?$")
_TARGET = re.compile(r"^quad(?P<k>\d+)(?:/(?P<node>[a-z_]+))?$")


class FaultSpecError(ValueError):
    """A malformed or impossible fault; the message names the spec (and the file, if any)."""


@dataclass(frozen=True)
class Fault:
    kind: str
    vehicle: int
    node: str | None          # None: the whole vehicle
    at_s: float
    duration_s: float | None = None
    spec: str = ""

    @property
    def target(self) -> str:
        return f"quad{self.vehicle}" + (f"/{self.node}" if self.node else "")

    @property
    def namespace(self) -> str:
        return f"/quad{self.vehicle}"

    @property
    def end_s(self) -> float:
        return self.at_s + (self.duration_s or 0.0)


def _seconds(text: str, what: str, spec: str) -> float:
    t = text[:-1] if text.endswith("s") else text
    try:
        v = float(t)
    except ValueError:
        raise FaultSpecError(f"fault '{spec}': {what} '{text}' is not a number of seconds (e.g. 15s)") from None
    if not math.isfinite(v) or v < 0:
        raise FaultSpecError(f"fault '{spec}': {what} must be a finite number >= 0, got '{text}'")
    return v


def parse_fault(text: str) -> Fault:
    """One ``KIND:TARGET@T[+D]`` spec (module doc); FaultSpecError names what is wrong."""
    spec = str(text).strip()
    m = _SPEC.match(spec)
    if not m:
        raise FaultSpecError(f"fault '{spec}': expected KIND:TARGET@T[+D] (e.g. kill:quad2@15s, "
                             f"stop:quad1/controller@10s+2s), kinds {', '.join(KINDS)}")
    kind = m["kind"]
    if kind not in KINDS:
        raise FaultSpecError(f"fault '{spec}': unknown kind '{kind}' (kinds: {', '.join(KINDS)})")
    tm = _TARGET.match(m["target"])
    if not tm:
        raise FaultSpecError(f"fault '{spec}': target '{m['target']}' is not quadK or quadK/NODE")
    node = tm["node"]
    if node is not None and node not in NODE_NAMES:
        raise FaultSpecError(f"fault '{spec}': unknown node '{node}' (nodes: {', '.join(NODE_NAMES)})")
    at = _seconds(m["at"], "time", spec)
    dur = None if m["dur"] is None else _seconds(m["dur"], "duration", spec)
    if kind in ("stop", "partition"):
        if dur is None or dur <= 0:
            raise FaultSpecError(f"fault '{spec}': {kind} needs a duration > 0: {kind}:{m['target']}@T+D")
    elif dur is not None:
        raise FaultSpecError(f"fault '{spec}': {kind} takes no duration (+D is for stop and partition)")
    if kind == "stop" and node is None:
        raise FaultSpecError(f"fault '{spec}': stop needs one node (stop:quadK/NODE@T+D)")
    if kind == "partition" and node is not None:
        raise FaultSpecError(f"fault '{spec}': partition cuts a vehicle's link, not a node (partition:quadK@T+D)")
    return Fault(kind, int(tm["k"]), node, at, dur, spec)


def _entry_text(entry, where: str) -> str:
    if isinstance(entry, str):
        return entry
    if isinstance(entry, dict):
        unknown = set(entry) - {"kind", "target", "at_s", "duration_s"}
        if unknown or not {"kind", "target", "at_s"} <= set(entry):
            raise FaultSpecError(f"{where}: a fault entry needs kind, target, at_s (and duration_s for stop, "
                                 f"partition){'; unknown keys ' + ', '.join(sorted(unknown)) if unknown else ''}")
        dur = entry.get("duration_s")
        return f"{entry['kind']}:{entry['target']}@{entry['at_s']}" + (f"+{dur}" if dur is not None else "")
    raise FaultSpecError(f"{where}: a fault entry is a string KIND:TARGET@T[+D] or a mapping, got {entry!r}")


def load_faults_file(path) -> list[Fault]:
    """Faults of a YAML file ``faults: [...]`` (module doc); errors name the file and the entry."""
    import yaml
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise FaultSpecError(f"--faults {p}: cannot read it ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise FaultSpecError(f"--faults {p}: not YAML ({exc})") from None
    entries = data.get("faults") if isinstance(data, dict) else None
    if not isinstance(entries, list):
        raise FaultSpecError(f"--faults {p}: expected a top-level 'faults:' list")
    out = []
    for i, e in enumerate(entries):
        where = f"--faults {p}, entry {i}"
        try:
            out.append(parse_fault(_entry_text(e, where)))
        except FaultSpecError as exc:
            raise FaultSpecError(f"{where}: {exc}") from None
    return out


def collect_faults(specs=(), files=()) -> list[Fault]:
    """Every fault of the ``--fault`` specs and ``--faults`` files, in time order (stable)."""
    faults = [parse_fault(s) for s in specs or ()]
    for f in files or ():
        faults += load_faults_file(f)
    return sorted(faults, key=lambda f: f.at_s)


def validate(faults: list[Fault], nodes_of: dict[int, list[str]], duration_s: float) -> None:
    """Check the faults against the fleet (``nodes_of``: vehicle -> its node names) and the flight.

    Each target must exist, each time lie within the flight, a restart must follow a kill of what
    it restarts, and a node may be killed only while it is up. FaultSpecError names the spec."""
    down: dict[tuple[int, str], bool] = {}
    for f in faults:
        if f.vehicle not in nodes_of:
            raise FaultSpecError(f"fault '{f.spec}': no vehicle quad{f.vehicle} in this fleet "
                                 f"(quad0..quad{max(nodes_of)})")
        names = nodes_of[f.vehicle]
        if f.node is not None and f.node not in names:
            raise FaultSpecError(f"fault '{f.spec}': quad{f.vehicle} has no {f.node} node "
                                 f"(its nodes: {', '.join(names)})")
        if f.end_s > duration_s:
            raise FaultSpecError(f"fault '{f.spec}': at {f.end_s:g} s it ends after the flight ({duration_s:g} s)")
        targets = [f.node] if f.node else names
        if f.kind == "kill":
            if all(down.get((f.vehicle, n)) for n in targets):
                raise FaultSpecError(f"fault '{f.spec}': {f.target} is already down at {f.at_s:g} s")
            for n in targets:
                down[(f.vehicle, n)] = True
        elif f.kind == "restart":
            if not any(down.get((f.vehicle, n)) for n in targets):
                raise FaultSpecError(f"fault '{f.spec}': restarts nothing — {f.target} is not killed before "
                                     f"{f.at_s:g} s")
            for n in targets:
                down[(f.vehicle, n)] = False


@dataclass(order=True)
class Action:
    """One timed step of the schedule: what the launcher does at sim time ``t_s``."""

    t_s: float
    seq: int
    op: str = field(compare=False)          # kill | restart | stop | cont | cut | heal
    fault: Fault = field(compare=False)


class FaultSchedule:
    """The faults as timed actions (stop → stop + cont, partition → cut + heal); ``due(t)`` pops
    those whose time has come, in order."""

    def __init__(self, faults: list[Fault]):
        acts = []
        for i, f in enumerate(faults):
            first = {"stop": "stop", "partition": "cut"}.get(f.kind, f.kind)
            acts.append(Action(f.at_s, 2 * i, first, f))
            if f.kind in ("stop", "partition"):
                acts.append(Action(f.end_s, 2 * i + 1, "cont" if f.kind == "stop" else "heal", f))
        self.pending = sorted(acts)

    def due(self, t_s: float) -> list[Action]:
        out = []
        while self.pending and self.pending[0].t_s <= t_s + 1e-9:
            out.append(self.pending.pop(0))
        return out


class LocalHosts:
    """Every process on this machine's loopback (``--hosts local``): nothing to partition.

    The hook the launcher calls for ``partition`` faults; hosts that can cut a vehicle's link
    (network namespaces) provide the same ``cut(host)`` / ``heal(host)``."""

    name = "local"
    can_partition = False

    def cut(self, host: str) -> None:
        raise FaultSpecError("partition needs --hosts netns (on --hosts local every node shares loopback)")

    def heal(self, host: str) -> None:
        raise FaultSpecError("partition needs --hosts netns (on --hosts local every node shares loopback)")


def check_hosts(faults: list[Fault], hosts) -> None:
    """FaultSpecError when a partition fault meets hosts that cannot cut a link."""
    for f in faults:
        if f.kind == "partition" and not getattr(hosts, "can_partition", False):
            raise FaultSpecError(f"fault '{f.spec}': partition needs --hosts netns "
                                 f"(these hosts: {getattr(hosts, 'name', hosts)})")
