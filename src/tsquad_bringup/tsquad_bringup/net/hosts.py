"""Where ``tsquad launch`` runs the nodes and on which clock: ``--hosts {local,netns}``, ``--clock``.

``attach`` validates the options and gives the ``Flight`` its ``NetSession``, the launcher's one
hook object for everything host- and clock-related (docs/network.md):

* ``local`` + ``lockstep`` (the default): nothing changes — one host, the lock-step /clock.
* ``--clock wall``: every node on its own wall clock (``use_sim_time`` false, no clock node);
  each ``dynamics_node`` writes its true state to ``<out>/hosts/<host>/quadK_state.bin``; the
  leader holds t = 0 until the launcher sets its ``start_time_s`` once the graph is up
  (``wallclock.fly``), and the flight is measured from those records (``net.metrics``).
* ``--hosts netns`` (implies ``--clock wall``): each vehicle's nodes in its own network
  namespace, the shared nodes and the launcher's own monitor in the ground namespace
  (``netns``); with ``--link``/``--partition`` a shaper (``shaper``) in every host namespace.

Why the launcher's monitor joins the ground host by ``setns`` instead of running in a child
process: it is the launcher's discovery check, progress line, recorder and (lock-step) result —
moving the calling thread into the ground namespace before its DDS participant exists keeps all
of that unchanged, while a child would need its own IPC for each. The launcher returns to its
own namespace before it removes the run's.
"""
from __future__ import annotations

import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..graph.flight import LaunchError
from .links import GROUND, SpecError, parse_links, parse_partitions

HOSTS = ("local", "netns")
#: SCHED_RR priority of the wall-clock control loop (and of the shapers: ``net.shaper``)
RT_PRIORITY = 10
#: the hosts are separate machines on one subnet (ROS 2 Jazzy's discovery range; the DDS configuration
#: of each host names its interface)
_NETNS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
CLOCKS = ("lockstep", "wall")


class HostsError(RuntimeError):
    """The hosts could not be set up (a namespace command or a shaper failed); the run stops."""


@dataclass
class NetConfig:
    hosts: str = "local"
    clock: str = "lockstep"
    links: dict = field(default_factory=dict)          # {vehicle host: LinkSpec}
    partitions: list = field(default_factory=list)

    @property
    def shaping(self) -> bool:
        return bool(self.partitions) or any(s.impaired for s in self.links.values())


def resolve(hosts: str, clock: str | None, links: list | None, partitions: list | None,
            n_vehicles: int, duration_s: float, composition: str = "none") -> NetConfig:
    """The options checked together; SpecError names the option at fault."""
    if hosts not in HOSTS:
        raise SpecError(f"--hosts must be one of {', '.join(HOSTS)}, got {hosts!r}")
    if clock is not None and clock not in CLOCKS:
        raise SpecError(f"--clock must be one of {', '.join(CLOCKS)}, got {clock!r}")
    if hosts == "netns":
        if clock == "lockstep":
            raise SpecError("--clock lockstep cannot cross hosts: --hosts netns runs every vehicle on its own "
                            "wall clock (--clock wall)")
        if composition not in ("none", "vehicle"):
            raise SpecError(f"--composition {composition} would put several vehicles in one process: with "
                            "--hosts netns use none or vehicle (one host per vehicle)")
        clock = "wall"
    if clock == "wall" and composition not in ("none", "vehicle"):
        raise SpecError(f"--composition {composition} hosts several vehicles' dynamics in one process; the "
                        "wall clock's ground-truth records are per vehicle: use none or vehicle")
    if hosts != "netns" and (links or partitions):
        raise SpecError(("--link" if links else "--partition") + " needs --hosts netns (the impairments act "
                        "on the links between the hosts)")
    cfg = NetConfig(hosts, clock or "lockstep")
    if hosts == "netns":
        cfg.links = parse_links(links, n_vehicles)
        cfg.partitions = parse_partitions(partitions, n_vehicles, duration_s)
    return cfg


def attach(flight, hosts: str = "local", clock: str | None = None, links: list | None = None,
           partitions: list | None = None) -> None:
    """Give ``flight`` its NetSession (its ``graph.hooks.Hosts``); LaunchError (bad input) naming
    the option at fault or what this machine lacks."""
    try:
        cfg = resolve(hosts, clock, links, partitions, flight.sc.n_vehicles, flight.duration, flight.composition)
    except SpecError as exc:
        raise LaunchError(str(exc)) from None
    if cfg.hosts == "netns":
        problem = netns_problem(cfg.shaping)
        if problem:
            raise LaunchError(problem)
    flight.net = NetSession(cfg, flight)
    flight.net.configure()


def netns_problem(shaping: bool) -> str | None:
    """Why ``--hosts netns`` cannot run here (one line), or None."""
    from . import netns
    if os.geteuid() != 0:
        return "--hosts netns needs root (it creates network namespaces); run as root or use --hosts local"
    missing = netns.missing_tools(shaping)
    if missing:
        return ("--hosts netns needs " + "; ".join(missing) + " — scripts/netns_setup.sh installs them (as root)")
    return None


class NetSession:
    """One launch's hosts and clock; the launcher calls configure → start → argv/env (per node) →
    fly (wall clock) → close → result/metrics."""

    def __init__(self, cfg: NetConfig, flight):
        self.cfg = cfg
        self.f = flight
        self.plan = None
        self.entry = None
        self.shapers: dict = {}            # host -> Popen
        self.shaper_stats: dict = {}
        self.t0_ns: int | None = None
        self.host_dir = Path(flight.out_dir).resolve() / "hosts"

    # --- what the launcher asks ---------------------------------------------------------------
    @property
    def wall(self) -> bool:
        return self.cfg.clock == "wall"

    @property
    def netns(self) -> bool:
        return self.cfg.hosts == "netns"

    def host_of(self, spec) -> str:
        from .netns import host_of_namespace
        if not self.netns:
            return "local"
        spaces = {host_of_namespace(ns) for _, ns in spec.nodes}
        return spaces.pop() if len(spaces) == 1 else GROUND

    def configure(self) -> None:
        """Node parameters of the chosen clock and hosts (before anything starts)."""
        if not self.wall:
            return
        net_params = self.f.cfg / "network.yaml"
        for s in self.f.specs:
            s.sim_time = False
            host = self.host_of(s)
            d = self.host_dir / host
            for name, ns in s.nodes:
                k = ns.strip("/")
                if name == "dynamics":
                    s.params["state_record"] = str(d / f"{k}_state.bin")
                elif name == "formation":
                    s.params["age_log"] = str(d / f"{k}_pose_ages.txt")
                elif name == "leader":
                    s.params["wait_for_start"] = True
            if self.netns and net_params.is_file():
                s.params_files = list(s.params_files) + [net_params]

    def start(self) -> None:
        """Create the hosts (netns), start the shapers, move the launcher into the ground host."""
        self.host_dir.mkdir(parents=True, exist_ok=True)
        for s in self.f.specs:
            (self.host_dir / self.host_of(s)).mkdir(parents=True, exist_ok=True)
        if not self.netns:
            return
        from . import netns
        try:
            self._start_netns()
        except (netns.NetError, OSError, RuntimeError) as exc:
            raise HostsError(f"could not set up the hosts: {exc}") from exc

    def _start_netns(self) -> None:
        from . import netns
        for run_id, names in netns.clean_stale():
            self.f.say(f"tsquad launch: removed what the dead run {run_id} left: {', '.join(names) or 'its record'}")
        self.plan = netns.plan(netns.new_run_id(), self.f.sc.n_vehicles)
        netns.write_record(self.plan, str(self.f.out_dir))
        netns.create(self.plan)
        for h in self.plan.hosts:
            (self.host_dir / h.name).mkdir(parents=True, exist_ok=True)
            (self.host_dir / h.name / "cyclonedds.xml").write_text(netns.cyclone_config(h))
        if self.cfg.shaping:
            self._start_shapers()
        self.f.say(f"tsquad launch: hosts {', '.join(f'{h.name} {h.address}' for h in self.plan.hosts)} "
                   f"(namespaces {netns.PREFIX}{self.plan.run_id}-*)"
                   + ("; links: " + "; ".join(f"{k} {v.describe()}" for k, v in self.cfg.links.items())
                      if self.cfg.shaping else ""))
        ground = self.plan.ground
        os.environ["CYCLONEDDS_URI"] = "file://" + str(self.host_dir / GROUND / "cyclonedds.xml")
        os.environ.update(_NETNS_ENV)          # rclpy: rmw_cyclonedds would otherwise keep discovery on localhost
        os.environ.pop("ROS_STATIC_PEERS", None)
        self.f.env["CYCLONEDDS_URI"] = os.environ["CYCLONEDDS_URI"]
        self.entry = netns.NamespaceEntry(ground.ns)
        self.entry.enter()

    def _start_shapers(self) -> None:
        from . import netns
        from .shaper import ShaperPlan
        links = {h: vars(s) for h, s in self.cfg.links.items()}
        addresses = {h.address: h.name for h in self.plan.hosts}
        for i, h in enumerate(self.plan.hosts):
            sp = ShaperPlan(h.name, h.address, h.ifname, f"{netns.PREFIX}{self.plan.run_id}", links, addresses,
                            [p.as_dict() for p in self.cfg.partitions], 0, seed=int(self.plan.run_id, 16) + i)
            path = self.host_dir / h.name / "shaper_plan.json"
            path.write_text(sp.to_json())
            log = open(self.f.log_dir / f"shaper_{h.name}.log", "wb")
            env = dict(os.environ, TSQUAD_PDEATHSIG="1", PYTHONUNBUFFERED="1")
            self.shapers[h.name] = subprocess.Popen(
                netns.exec_argv(h.ns, [sys.executable, "-m", "tsquad_bringup.net.shaper", str(path)]),
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, env=env, start_new_session=True)
            log.close()
        deadline = time.monotonic() + 30.0
        for name, p in self.shapers.items():      # each says "ready" once its queue and rule are in place
            line = _readline(p.stdout, deadline)
            if line.strip() != "ready":
                raise RuntimeError(f"the shaper of {name} did not start ({line.strip() or 'no answer'}): see "
                                   f"{self.f.log_dir / f'shaper_{name}.log'}")

    def realtime(self, spec) -> bool:
        """Wall clock, as root: the 100 Hz control loop (dynamics, controller) runs SCHED_RR. On a
        vehicle it has a computer of its own; on this shared machine a starved loop holds each command
        for 40-75 ms instead of 10 ms and the attitude loop diverges (measured: four vehicles lost at
        load average ~50), where the lock-step clock would only have slowed down."""
        return (self.wall and os.geteuid() == 0 and shutil.which("chrt") is not None
                and any(name in ("dynamics", "controller") for name, _ in spec.nodes))

    def argv(self, spec) -> list[str]:
        a = spec.argv()
        if self.realtime(spec):
            a = ["chrt", "--rr", str(RT_PRIORITY), *a]
        if not self.netns:
            return a
        from .netns import exec_argv
        return exec_argv(self.plan.host(self.host_of(spec)).ns, a)

    def env(self, spec, base: dict) -> dict:
        env = dict(base)
        if self.realtime(spec):            # no BLAS worker threads spinning at real-time priority
            env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        if self.netns:
            uri = "file://" + str(self.host_dir / self.host_of(spec) / "cyclonedds.xml")
            env.update(_NETNS_ENV, CYCLONEDDS_URI=uri)
            env.pop("ROS_STATIC_PEERS", None)
        return env

    def dead_helpers(self) -> list[str]:
        return [f"shaper of {h}" for h, p in self.shapers.items() if p.poll() is not None]

    def begin(self, t0_ns: int) -> None:
        """The flight's time origin is known: tell the shapers (partitions are relative to it)."""
        self.t0_ns = int(t0_ns)
        self._tell(f"start {self.t0_ns}")

    # --- the partition hook of the fault supervisor (faults' ``hosts.cut/heal``) ----------------
    @property
    def name(self) -> str:
        return self.cfg.hosts

    @property
    def can_partition(self) -> bool:
        """Cutting a link needs the shapers: netns with any --link or --partition."""
        return self.netns and self.cfg.shaping

    def cut(self, host: str) -> None:
        self._tell(f"cut {host}")

    def heal(self, host: str) -> None:
        self._tell(f"heal {host}")

    def _tell(self, line: str) -> None:
        for p in self.shapers.values():
            try:
                p.stdin.write((line + "\n").encode())
                p.stdin.flush()
            except (BrokenPipeError, OSError):
                pass

    def fly(self) -> int:
        from .wallclock import fly
        return fly(self.f)

    def close(self) -> None:
        """Back to the launcher's namespace, stop the shapers (their statistics), remove the hosts.
        SIGINT/SIGTERM are ignored meanwhile: a second Ctrl-C must not leave half a run behind."""
        if not self.netns or self.plan is None:
            return
        old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            if self.entry is not None:
                self.entry.leave()
                self.entry = None
            for name, p in self.shapers.items():
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            for name, p in self.shapers.items():
                try:
                    out, _ = p.communicate(timeout=5.0)
                except subprocess.TimeoutExpired:
                    p.kill()
                    out, _ = p.communicate()
                for line in (out or b"").decode(errors="replace").splitlines():
                    if line.startswith("{"):
                        try:
                            self.shaper_stats[name] = json.loads(line)
                        except ValueError:
                            pass
            from . import netns
            netns.destroy(self.plan.run_id, self.plan.namespaces)
        finally:
            for s, h in old.items():
                signal.signal(s, h)

    # --- measurement --------------------------------------------------------------------------
    def records(self) -> list:
        from tsquad_dynamics.state_record import read_state_record
        out = []
        for k in range(self.f.sc.n_vehicles):
            host = f"quad{k}" if self.netns else "local"
            out.append(read_state_record(self.host_dir / host / f"quad{k}_state.bin"))
        return out

    def result(self, monitor):
        from . import metrics as net_metrics
        refs = [list(r) for r in getattr(monitor, "refs", [])]        # truth_result sorts them by stamp
        return net_metrics.truth_result(self.f.sc, self.f.ops, self.records(), refs, self.t0_ns, self.f.duration,
                                        monitor.step_ns, self.f.wall_fly)

    def metrics(self, result) -> dict:
        """``network`` and ``partitions`` of metrics.json (wall clock; netns adds the hosts and links)."""
        from . import metrics as net_metrics
        if not self.wall:
            return {}
        import numpy as np
        n = self.f.sc.n_vehicles
        ages, neighbours = {}, {}
        for k in range(1, n):
            host = f"quad{k}" if self.netns else "local"
            path = self.host_dir / host / f"quad{k}_pose_ages.txt"
            if path.is_file():
                ages[k] = np.loadtxt(path, dtype=np.int64, ndmin=2).reshape(-1, 3)
            neighbours[k] = [j for j in range(1, n) if j != k]
        records = self.records()
        out = {"clock": "wall", "start_time_ns": self.t0_ns,
               "network": {"hosts": self._hosts(), "link": {h: s.as_dict() for h, s in self.cfg.links.items()},
                           "path_rule": "a packet between two hosts is impaired once, at the receiver, with the "
                                        "worse of the two hosts' link specs",
                           "pose_age_ms": net_metrics.pose_ages(ages, self.t0_ns, self.f.duration),
                           "delivered_fraction": net_metrics.delivered_fraction(ages, records, neighbours, self.t0_ns,
                                                                                self.f.duration),
                           "shaper": self.shaper_stats,
                           "delay_compensation": self.formation_setting("delay_compensation", "none"),
                           "ground_truth": "each vehicle's own state record (hosts/<host>/quadK_state.bin), "
                                           "merged after the run"},
               "partitions": net_metrics.partition_metrics(result, self.cfg.partitions)}
        return out

    def formation_setting(self, key: str, default):
        """What the followers' formation nodes were given for ``key`` (their params files, then the
        launch's per-node parameters): one value, or {node: value} if they differ."""
        vals = {_fqn(name, ns): s.given(name, ns).get(key, default)
                for s in self.f.specs for name, ns in s.nodes if name == "formation"}
        distinct = set(map(str, vals.values()))
        return next(iter(vals.values())) if len(distinct) == 1 else (vals or default)

    def _hosts(self) -> dict:
        if not self.netns:
            return {"local": {"address": "loopback",
                              "nodes": sorted(_fqn(name, ns) for s in self.f.specs for name, ns in s.nodes)}}
        out = {}
        for h in self.plan.hosts:
            out[h.name] = {"address": h.address, "interface": h.ifname, "namespace": h.ns,
                           "nodes": sorted(_fqn(name, ns) for s in self.f.specs if self.host_of(s) == h.name
                                           for name, ns in s.nodes),
                           "processes": sorted(s.fqn for s in self.f.specs if self.host_of(s) == h.name)}
        out[GROUND]["nodes"].append("/launcher")
        return out


def _fqn(name: str, ns: str) -> str:
    return (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name


def _readline(stream, deadline: float) -> str:
    """One line from a child's stdout pipe, waiting at most until ``deadline`` (monotonic)."""
    buf = b""
    fd = stream.fileno()
    while time.monotonic() < deadline:
        r, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        if not r:
            break
        c = os.read(fd, 1)
        if not c:
            break
        if c == b"\n":
            return buf.decode(errors="replace")
        buf += c
    return buf.decode(errors="replace")


def clean_command() -> int:
    """``tsquad launch --clean``: remove what dead netns runs left; live runs are left alone."""
    from . import netns
    if os.geteuid() != 0:
        print("tsquad launch --clean: needs root (network namespaces)", file=sys.stderr)
        return 2
    removed = netns.clean_stale()
    alive = [r for r in netns.runs() if r.alive]
    for run_id, names in removed:
        print(f"removed run {run_id}: {', '.join(names) or 'its state record'}")
    for r in alive:
        print(f"left alone: run {r.run_id} (launcher pid {r.pid} is alive)")
    if not removed and not alive:
        print("nothing to clean")
    return 0
