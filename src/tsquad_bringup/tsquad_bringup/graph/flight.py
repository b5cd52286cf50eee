"""What one ``tsquad launch`` is asked (``LaunchOptions``) and what it holds while it runs (``Flight``).

``graph.prepare.prepare`` turns the options into a ``Flight`` (or raises ``LaunchError``); the
stages (``graph.stages``), the hosts (``net.hosts.NetSession``) and the fault supervisor
(``faults.supervisor.Supervisor``) read and fill it. Exit codes are the command's (``launcher``).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from .hooks import Hosts, Supervision

EXIT_OK, EXIT_NODE_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class LaunchError(Exception):
    """The launch cannot go on; ``str(exc)`` is the one line to print, ``code`` the exit code
    (``EXIT_BAD_INPUT`` unless said otherwise)."""

    def __init__(self, message: str, code: int = EXIT_BAD_INPUT):
        super().__init__(message)
        self.code = code


@dataclass
class LaunchOptions:
    """Everything ``tsquad launch`` takes, one field per option of the command (docs/graph.md);
    the defaults are the command's."""

    #: scenario name (``config/scenarios``: x, xy, xyz, sine) or a scenario file's path
    scenario: str
    #: operating-point set: ``original`` (Table 3.1), ``uniform`` (Table 3.5) or a path
    ops: str = "original"
    #: follower count (None: the scenario's)
    followers: int | None = None
    #: where the followers start (``tsquad_formation.scenario.STARTS``, ``with_overrides``)
    starts: str = "auto"
    #: sim seconds to fly (None: the scenario's)
    duration: float | None = None
    #: ``auto``, ``rclpy`` or ``standalone``: the runtime of the launcher's monitor and of every node
    runtime: str = "auto"
    #: MCAP file to record every topic to (None: no recording)
    record: str | None = None
    #: output directory (``metrics.json``, plots, ``logs/``)
    out: str = "out/launch"
    #: sim seconds per wall second of the lock-step clock (0: as fast as possible; None:
    #: ``config/nodes/clock.yaml``)
    real_time_factor: float | None = None
    #: plant model of every ``dynamics_node``: ``nonlinear`` or ``ts``
    plant: str = "nonlinear"
    #: wall seconds the graph may take to come up
    discovery_timeout: float = 60.0
    #: no progress line, summary or notes (errors still go to stderr)
    quiet: bool = False
    #: process layout ``none``, ``vehicle``, ``fleet`` or ``split[:K]`` (None:
    #: ``fleet.DEFAULT_COMPOSITION``, or ``none`` with faults: they kill single nodes)
    composition: str | None = None
    #: extra parameters per node name, ``{name: {param: value}}``; ``{ns}`` in a string value
    #: becomes the node's namespace without its slash
    node_params: dict | None = None
    #: ``--fault`` specs, ``KIND:TARGET@T[+D]`` (docs/faults.md)
    faults: list | None = None
    #: ``--faults`` YAML files of the same specs
    faults_files: list | None = None
    #: ``local`` (loopback) or ``netns`` (a network namespace per vehicle; docs/network.md)
    hosts: str = "local"
    #: ``lockstep`` or ``wall`` (None: lockstep; wall with ``netns``)
    clock: str | None = None
    #: ``--link`` impairments, ``[HOST:]delay=150ms,jitter=20ms,loss=10%`` (netns)
    links: list | None = None
    #: ``--partition`` cuts, ``HOST@START+LENGTH`` (netns)
    partitions: list | None = None

    @property
    def has_faults(self) -> bool:
        return bool(self.faults or self.faults_files)

    @property
    def from_records(self) -> bool:
        """A lock-step flight on this host, unrecorded and without faults, is measured from the
        nodes' records instead of their topics (``prepare.RECORDS``; docs/performance.md)."""
        return not self.record and not self.has_faults and self.hosts == "local" and self.clock != "wall"


@dataclass
class Flight:
    """One ``tsquad launch`` in progress: what was prepared, started and measured."""

    sc: object
    ops: str
    runtime: str
    specs: list
    cfg: Path
    out_dir: Path
    log_dir: Path
    duration: float
    #: the environment of every node process (``processes.child_env``)
    env: dict
    plant: str = "nonlinear"
    composition: str = "none"
    record: str | None = None
    quiet: bool = False
    #: what the launcher's own process needs in its environment while it flies (runtime, DDS
    #: configuration); set for the run only (``processes.scoped_environ``), never by ``prepare``
    own_env: dict = field(default_factory=dict)
    children: list = field(default_factory=list)
    clock: object = None              # the lock-step clock's Child
    monitor: object = None
    executor: object = None
    discovery_s: float = 0.0
    wall_fly: float = 0.0         # wall seconds from the first step the launcher saw to the final one
    sim_flown: float = 0.0        # sim seconds between those two steps
    cpu_pct: dict = field(default_factory=dict)
    recording_missing: list = field(default_factory=list)
    t_wall0: float = 0.0
    faults: list = field(default_factory=list)
    #: the partition hook the faults are checked against (``faults.spec.LocalHosts`` or the session)
    hosts: object = None
    #: the fault supervisor (faults, respawns, crashes; ``faults.supervisor.Supervisor``)
    supervisor: Supervision | None = None
    #: hosts and clock (``net.hosts.NetSession``: --hosts, --clock, --link, --partition)
    net: Hosts | None = None
    #: the records the flight is measured from, per parameter (``prepare.RECORDS``; None: from the topics)
    records: dict | None = None

    @property
    def expected(self) -> set:
        return {n for s in self.specs for n in s.nodes}

    def say(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr)
