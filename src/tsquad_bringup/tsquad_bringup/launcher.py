"""``tsquad launch``: the formation as a multi-process node graph.

One process per node (``python -m <module> --ros-args -r __ns:=/quadK -r __node:=...
--params-file config/...``), each in its own process group and with a parent-death
signal, so no child outlives the launcher.  Sequence:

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

Faults (``--fault``/``--faults``, docs/faults.md): ``supervisor.Supervisor`` applies them during
step 4 on the lock-step clock, respawns nodes by their policy and counts crashes; ``fault_report``
measures them. ``partition`` faults go to the hosts (``--hosts netns``; the same as ``--partition``).

With ``--clock wall`` / ``--hosts netns`` the hosts and the clock go through one hook object,
``hosts.NetSession`` (namespaces, shapers, the wall-clock flight stage instead of 3 and the
drain, the ground-truth result): docs/network.md.

Exit codes: 0 success, 1 a node failed (died without a fault or respawn, bad parameter, graph
never came up), 2 bad input (a malformed fault included), 130 interrupted (Ctrl-C / SIGTERM).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from tsquad_msgs_py import interrupts

from .fleet import (  # noqa: F401
    DEFAULT_COMPOSITION,
    NodeSpec,
    clock_readers,
    clock_spec,
    fleet_nodes,
    layout_advice,
    lockstep_references,
)

EXIT_OK, EXIT_NODE_FAILED, EXIT_INTERRUPTED = 0, 1, 130


def child_env(runtime: str) -> dict:
    from tsquad_msgs_py import LOOPBACK_CONFIG
    env = dict(os.environ)
    if not env.get("CYCLONEDDS_URI", "").strip():
        env["CYCLONEDDS_URI"] = "file://" + LOOPBACK_CONFIG      # DDS stays on this machine
    env["TSQUAD_RUNTIME"] = runtime
    env["TSQUAD_PDEATHSIG"] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    # one BLAS thread per node process unless the user chose otherwise: a node's linear algebra is
    # 12 x 12, and OpenBLAS's worker pool cost 0.13 s of CPU at numpy's import in each of a fleet's
    # processes (a 41-vehicle start: ~6 s of CPU), and could spin beside a SCHED_FIFO control loop
    for var in BLAS_THREAD_VARS:
        env.setdefault(var, "1")
    return env


#: the thread-count variables of numpy's BLAS builds (OpenBLAS, OpenMP, MKL)
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class Child:
    def __init__(self, spec: NodeSpec, env: dict, log_dir: Path, argv: list | None = None, append: bool = False):
        self.spec = spec
        self.log_path = log_dir / (spec.fqn.strip("/").replace("/", "_") + ".log")
        self._log = open(self.log_path, "ab" if append else "wb")
        if append:                  # a respawned node writes on in the same log
            self._log.write(f"--- started again at {time.strftime('%H:%M:%S')} ---\n".encode())
            self._log.flush()
        self.log_mark = self._log.tell()
        self.proc = subprocess.Popen(argv or spec.argv(), env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self.started = time.monotonic()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self):
        return self.proc.poll()

    def signal(self, sig) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def tail(self, lines: int = 12) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join("    " + t for t in text[-lines:])

    def close(self):
        self._log.close()


def stop_all(children: list[Child], grace_int: float = 3.0, grace_term: float = 2.0) -> None:
    """SIGINT → (grace) → SIGTERM → (grace) → SIGKILL, every child in its own process group
    (a stopped one is continued first, so it can hear them)."""
    for c in children:
        c.signal(signal.SIGCONT)
    for sig, grace in ((signal.SIGINT, grace_int), (signal.SIGTERM, grace_term), (signal.SIGKILL, 5.0)):
        alive = [c for c in children if c.poll() is None]
        if not alive:
            break
        for c in alive:
            c.signal(sig)
        deadline = time.monotonic() + grace
        for c in alive:
            try:
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for c in children:
        c.close()


class Progress:
    def __init__(self, duration: float, stream=sys.stderr):
        self.duration = duration
        self.stream = stream
        self.last = 0.0
        self.tty = stream.isatty()

    def show(self, t: float, rtf: float, extra="", force: bool = False) -> None:
        """``extra``: text, or a callable giving it (called only when the line is shown)."""
        now = time.monotonic()
        if not force and now - self.last < (0.25 if self.tty else 2.0):
            return
        self.last = now
        if callable(extra):
            extra = extra()
        frac = min(1.0, t / self.duration) if self.duration > 0 else 0.0
        bar = "#" * int(frac * 30)
        line = f"flying [{bar:<30}] {t:6.2f}/{self.duration:.2f} s sim  rtf {rtf:4.2f}  {extra}"
        if self.tty:
            self.stream.write("\r" + line + "  ")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def done(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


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
    env: dict
    plant: str = "nonlinear"
    composition: str = "none"
    record: str | None = None
    quiet: bool = False
    children: list = field(default_factory=list)
    clock: Child | None = None
    monitor: object = None
    executor: object = None
    discovery_s: float = 0.0
    wall_fly: float = 0.0         # wall seconds from the first step the launcher saw to the final one
    sim_flown: float = 0.0        # sim seconds between those two steps
    cpu_pct: dict = field(default_factory=dict)
    recording_missing: list = field(default_factory=list)
    t_wall0: float = 0.0
    faults: list = field(default_factory=list)
    hosts: object = None
    supervisor: object = None
    #: hosts and clock (``hosts.NetSession``: --hosts, --clock, --link, --partition)
    net: object = None
    #: the records the flight is measured from, per parameter (``RECORDS``; None: from the topics)
    records: dict | None = None

    @property
    def expected(self) -> set:
        return {n for s in self.specs for n in s.nodes}

    def say(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr)


def run_launch(*args, **kwargs) -> int:
    """Fly the scenario as a node graph; returns the exit code (``_run_launch`` has the arguments).

    The runtime choice (``$TSQUAD_RUNTIME``, which the launcher's own monitor and its children read)
    holds for this call only: a caller's environment is as it was afterwards, so a later
    ``init()`` in the same process is not steered to the launch's runtime."""
    from tsquad_msgs_py import select as rt_select
    before = os.environ.get(rt_select.ENV_VAR)
    try:
        return _run_launch(*args, **kwargs)
    finally:
        if before is None:
            os.environ.pop(rt_select.ENV_VAR, None)
        else:
            os.environ[rt_select.ENV_VAR] = before


def _run_launch(scenario: str, ops: str = "original", followers: int | None = None, duration: float | None = None,
               runtime: str = "auto", record: str | None = None, out: str = "out/launch",
               real_time_factor: float | None = None, plant: str = "nonlinear",
               discovery_timeout: float = 60.0, quiet: bool = False, composition: str | None = None,
               node_params: dict | None = None, faults: list | None = None, faults_files: list | None = None,
               hosts: str = "local", clock: str | None = None,
               links: list | None = None, partitions: list | None = None, starts: str = "auto") -> int:
    """Fly the scenario as a node graph; returns the exit code (module doc).

    ``starts``: where the followers start (``tsquad_formation.scenario.STARTS``, ``with_overrides``).

    Stages: ``_prepare`` (runtime, scenario, node list) → ``_spawn`` → ``_discover`` →
    ``_fly`` (clock, progress) → ``_drain`` (the last samples) → ``_collect`` (metrics, plots)."""
    if composition is None:         # faults kill single nodes: one process per node then (docs/faults.md)
        composition = "none" if (faults or faults_files) else DEFAULT_COMPOSITION
    # a lock-step flight on this host, unrecorded and without faults, is measured from the nodes'
    # records instead of their topics (RECORDS, graph_monitor.GraphMonitor; docs/performance.md)
    from_records = not record and not (faults or faults_files) and hosts == "local" and clock != "wall"
    flight = _prepare(scenario, ops, followers, duration, runtime, record, out, plant, composition, node_params, quiet,
                      from_records, starts)
    if isinstance(flight, int):
        return flight
    from .fault_report import partitions_of, prepare_faults
    from .hosts import HostsError, attach
    try:
        partitions = list(partitions or []) + partitions_of(faults, faults_files)
    except ValueError as exc:
        print(f"tsquad launch: {exc}", file=sys.stderr)
        return 2
    bad = attach(flight, hosts, clock, links, partitions)
    if bad:
        return bad
    code = prepare_faults(flight, faults, faults_files, flight.net)
    if code:
        return code
    from tsquad_msgs_py import runtime as rt

    interrupted = {"flag": False}

    def on_term(signum, frame):
        interrupted["flag"] = True
        interrupts.interrupt()      # KeyboardInterrupt, but never inside a take (tsquad_msgs_py.interrupts)

    old_term = signal.signal(signal.SIGTERM, on_term)
    old_int = None
    code = EXIT_OK
    recorder = None
    try:
        flight.net.start()          # netns: the hosts, the shapers, the launcher into the ground host
        rt.init(["tsquad-launch", "--ros-args", "-p", f"use_sim_time:={'false' if flight.net.wall else 'true'}"],
                runtime=flight.runtime)
        # after init: rclpy installs its own SIGINT handler, which shuts its context down quietly
        # instead of raising, and the launcher would fly on and exit 0; Ctrl-C must stop every node
        old_int = signal.signal(signal.SIGINT, on_term)
        if record:
            from .recorder import McapRecorder
            recorder = McapRecorder(record)
        _spawn(flight, recorder)
        code = _discover(flight, discovery_timeout)
        if code == EXIT_OK:
            code = flight.net.fly() if flight.net.wall else _fly(flight, real_time_factor)
        if code == EXIT_OK and not flight.net.wall:
            _drain(flight)
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
        print("\ntsquad launch: interrupted, stopping every node", file=sys.stderr)
    except HostsError as exc:
        code = EXIT_NODE_FAILED
        print(f"tsquad launch: {exc}", file=sys.stderr)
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
    if flight.supervisor is not None:
        flight.supervisor.write_pids()
    leftovers = [c.spec.fqn for c in flight.children if c.poll() is None]
    if leftovers:
        print(f"tsquad launch: could not stop {leftovers}", file=sys.stderr)
    if code != EXIT_OK or flight.monitor is None:
        return code
    _collect(flight)
    return EXIT_OK


#: the files an unrecorded lock-step flight is measured from: (node name, its parameter, the file's
#: name after its namespace, in the log folder)
RECORDS = (("dynamics", "state_record", "state.bin"), ("formation", "reference_record", "reference.bin"),
           ("leader", "reference_record", "reference.bin"))


def _prepare(scenario, ops, followers, duration, runtime, record, out, plant, composition, node_params, quiet,
             from_records: bool = False, starts: str = "auto"):
    """Runtime, scenario and the fleet's node list; an exit code (2) on bad input. ``from_records``:
    the nodes write their records (``RECORDS``) into the log folder, which the flight is measured from."""
    from tsquad_msgs_py import select as rt_select
    try:
        name = rt_select.resolve(None if runtime == "auto" else runtime)
    except (RuntimeError, ValueError) as exc:
        print(f"tsquad launch: {exc}", file=sys.stderr)
        return 2
    msg_mod = sys.modules.get("tsquad_msgs_py.msg")
    bound = getattr(msg_mod, "RUNTIME", None) if msg_mod is not None and msg_mod.is_bound() else None
    if bound not in (None, name):     # an embedding process (a test, a notebook) already chose
        print(f"tsquad launch: this process's messages are bound to the {bound!r} runtime; "
              f"a {name!r} launch needs its own process (tsquad launch --runtime {name})", file=sys.stderr)
        return 2
    from tsquad_msgs_py.standalone.config import domain_id
    try:                                          # before anything starts: every node reads it
        domain_id()
    except ValueError as exc:
        print(f"tsquad launch: {exc} (environment)", file=sys.stderr)
        return 2
    os.environ[rt_select.ENV_VAR] = name          # before tsquad_msgs_py.msg is first bound
    from tsquad_formation.scenario import load_scenario, with_overrides
    from tsquad_msgs_py.params_file import ConfigError, config_dir

    out_dir = Path(out)
    log_dir = out_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    try:
        sc = with_overrides(load_scenario(scenario), followers, starts=starts)
        ks = (node_params or {}).get("formation", {}).get("k_spacing")
        if ks is not None:            # the formation nodes get it as a parameter; the offline twin from sc
            from tsquad_formation.logic import reshaped
            sc = reshaped(sc, sc, "k_spacing", ks)
    except (ConfigError, ValueError) as exc:
        print(f"tsquad launch: {exc}", file=sys.stderr)
        return 2
    cfg = config_dir()
    specs = fleet_nodes(sc, sc.path, ops, cfg, plant, composition)
    records = None
    given = node_params or {}
    if from_records and not any(given.get(node, {}).get(param) for node, param, _ in RECORDS):
        # each plant's states and each formation or leader node's references, written where they are made
        records, node_params, logs = {}, dict(given), log_dir.resolve()
        for node, param, suffix in RECORDS:
            node_params[node] = {**node_params.get(node, {}), param: str(logs / f"{{ns}}_{suffix}")}
            records[param] = [logs / f"quad{k}_{suffix}" for k in range(sc.n_vehicles)]
        for r in {r for paths in records.values() for r in paths}:
            r.unlink(missing_ok=True)               # a previous flight's: never measured as this one's
    for s_ in specs:      # extra parameters per node name ({ns} is replaced by the namespace)
        for key, val in (node_params or {}).get(s_.name, {}).items():
            s_.params[key] = val.format(ns=s_.namespace.strip("/")) if isinstance(val, str) else val
    if node_params and any(s_.hosts for s_ in specs):
        _composed_node_params(specs, node_params, log_dir)
    from .gain_cache import warm_gain_cache
    designed = warm_gain_cache(sc, ops, specs)     # once here, not in every controller at once
    if designed and not quiet:
        print(f"tsquad launch: designed the LQR gains of {len(designed)} controller configuration(s) "
              f"once, cached in {designed[0].parent}", file=sys.stderr)
    advice = layout_advice(sc.n_vehicles, composition or "none")
    if advice and not quiet:
        print(f"tsquad launch: note: {advice}", file=sys.stderr)
    env = child_env(name)
    os.environ.setdefault("CYCLONEDDS_URI", env["CYCLONEDDS_URI"])
    f = Flight(sc, ops, name, specs, cfg, out_dir, log_dir, float(sc.duration if duration is None else duration),
               env, plant, composition, record, quiet)
    f.records = records
    return f


def _composed_node_params(specs, node_params: dict, log_dir: Path) -> None:
    """The per-node-name parameters for nodes hosted in composed processes: a params file with one
    ``/quadK/<name>`` section per hosted node (``{ns}`` formatted), given to every composed process
    (so the offline twin reads them from the params files as the nodes do)."""
    import yaml
    doc = {}
    for s_ in specs:
        for name, ns in (s_.hosts or []):
            vals = {k: (v.format(ns=ns.strip("/")) if isinstance(v, str) else v)
                    for k, v in node_params.get(name, {}).items()}
            if vals:
                doc[f"{ns.rstrip('/')}/{name}"] = {"ros__parameters": vals}
    path = log_dir / "node_params.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=True))
    for s_ in specs:
        if s_.hosts:
            s_.params_files.append(path)


def _spawn(f: Flight, recorder) -> None:
    """The launcher's own monitor node, then one process per node spec."""
    from tsquad_msgs_py import runtime as rt

    from .graph_monitor import GraphMonitor
    f.t_wall0 = time.monotonic()
    f.monitor = GraphMonitor(f.sc.n_vehicles, recorder, records=(f.records or {}).get("state_record"),
                             reference_records=(f.records or {}).get("reference_record"))
    f.executor = rt.SingleThreadedExecutor()
    f.executor.add_node(f.monitor)
    for s in f.specs:
        f.children.append(Child(s, f.net.env(s, f.env), f.log_dir, f.net.argv(s)))
    _write_pids(f.log_dir, f.children)
    from .supervisor import Supervisor
    f.supervisor = Supervisor(f, f.faults, f.hosts,
                              lambda spec: Child(spec, f.net.env(spec, f.env), f.log_dir, f.net.argv(spec),
                                                 append=True))
    f.say(f"tsquad launch: {f.sc.name} ({f.sc.n} followers), ops {f.ops}, {f.duration:g} s, runtime {f.runtime}: "
          f"{len(f.children)} node processes (logs in {f.log_dir})")


def _discover(f: Flight, timeout: float) -> int:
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
    failure = dead()
    if failure:
        for c in failure:
            print(f"tsquad launch: node {c.spec.fqn} exited with code {c.poll()} during start-up:\n"
                  f"{c.tail()}", file=sys.stderr)
    else:
        missing = f.expected - set(f.monitor.get_node_names_and_namespaces())
        advice = layout_advice(f.sc.n_vehicles, f.composition or "none") or (
            "if the machine is busy, retry when it is quieter, or use --composition split (one process per core)")
        print(f"tsquad launch: the graph did not come up within {timeout:g} s "
              f"(missing: {sorted(missing) or 'publishers'}); {len(f.children)} processes in layout "
              f"'{f.composition}': {advice}", file=sys.stderr)
    return EXIT_NODE_FAILED


def _fly(f: Flight, real_time_factor: float | None) -> int:
    """Start the clock and spin until it has flown the duration; EXIT_NODE_FAILED if a node dies."""
    from .graph_metrics import load_rates
    # the references too: every input a node reads at its tick was published before that step
    spec = clock_spec(f.sc, f.cfg, f.duration, clock_readers(f.specs), real_time_factor,
                      references=lockstep_references(f.sc, load_rates(f.cfg, f.specs)))
    if f.supervisor.pause_times():          # the clock holds at each fault time until the launcher applied it
        spec.params["pause_at_s"] = f.supervisor.pause_times()
    f.clock = Child(spec, f.env, f.log_dir)
    f.children.append(f.clock)
    _write_pids(f.log_dir, f.children)
    prog = Progress(f.duration, sys.stderr)
    # The flight's wall time runs from the first step the launcher sees to the final one: the clock
    # process's exit after its last step (0.2 s at 8 vehicles, 3 s at 16 on a loaded VM) is not flight
    t_fly0 = t_end = None
    sim0 = sim_end = 0.0
    cpu0, cpu_end = {}, {}
    final = f.duration - 0.5 / f.monitor.rate_hz if f.duration and f.duration > 0 else float("inf")
    code = EXIT_OK
    while True:
        f.executor.spin_once(timeout_sec=0.05)
        f.monitor.drain()
        t_sim = f.monitor.sim_time()
        if f.supervisor.poll(t_sim, f.clock) is not None:     # faults, respawns; a crash without respawn
            code = EXIT_NODE_FAILED
            break
        if t_sim > 0 and t_fly0 is None:
            t_fly0, sim0 = time.monotonic(), t_sim
            cpu0 = {c.pid: cpu_seconds(c.pid) for c in f.children}
        if t_end is None and t_fly0 is not None and t_sim >= final:
            t_end, sim_end = time.monotonic(), t_sim
            cpu_end = _cpu_now(f, cpu0)
        if not f.quiet and t_fly0 is not None:
            wall = time.monotonic() - t_fly0
            # the measure of metrics.json's real_time_factor: sim and wall time from the first step seen
            prog.show(t_sim, (t_sim - sim0) / wall if wall > 0 else 0.0, f.monitor.status)
        rc = f.clock.poll()
        if rc is not None:
            if rc != 0:
                print(f"\ntsquad launch: the clock stopped with code {rc}:\n{f.clock.tail()}", file=sys.stderr)
                code = EXIT_NODE_FAILED
            break
    if t_end is None:           # stopped before the final step: the flight ends here
        t_end, sim_end = time.monotonic(), f.monitor.sim_time()
        cpu_end = _cpu_now(f, cpu0)
    f.wall_fly = t_end - (t_fly0 if t_fly0 is not None else t_end)
    f.sim_flown = max(0.0, sim_end - sim0)
    if t_fly0 is not None:
        f.cpu_pct = {c.spec.fqn: round(100.0 * (cpu_end[c.pid] - cpu0[c.pid]) / max(f.wall_fly, 1e-9), 2)
                     for c in f.children if c.pid in cpu_end}
    if not f.quiet:
        prog.show(f.monitor.sim_time(), f.sim_flown / max(f.wall_fly, 1e-9), f.monitor.status(), force=True)
        prog.done()
    return code


def _cpu_now(f: Flight, cpu0: dict) -> dict:
    """CPU seconds now of every node process that was up at the first step (pid -> s; the lock-step
    clock's own is left out, as it was when it had exited before the figures were taken)."""
    return {c.pid: cpu_seconds(c.pid) for c in f.children if c.pid in cpu0 and c is not f.clock and c.poll() is None}


def _drain(f: Flight, timeout: float = 10.0, cap: float = 300.0, clock=time.monotonic) -> None:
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


def _collect(f: Flight) -> None:
    """metrics.json (formation metrics, agreement with the offline graph simulation, timing), plots."""
    from . import graph_metrics as gm
    if f.monitor.records is not None:
        bad = f.monitor.load_records()
        if bad:
            print(f"tsquad launch: warning: no record from {', '.join(bad)}", file=sys.stderr)
    graph = f.net.result(f.monitor) if f.net.wall else f.monitor.result(f.sc, f.ops, f.wall_fly)
    offline = gm.simulate_graph(f.sc, f.ops, duration=f.duration, plant=f.plant, specs=f.specs)
    warn_counts, malformed, taken = {}, {}, 0
    for c in f.children:
        try:
            text = c.log_path.read_text(errors="replace")
        except OSError:
            continue
        warn_counts[c.spec.fqn] = text.count("[WARN]")
        taken += samples_taken(text)
        bad = malformed_counts(text)
        if bad:
            malformed[c.spec.fqn] = bad
    rates = gm.load_rates(specs=f.specs)          # what the nodes were given, as the offline twin reads it
    cpu = f.cpu_pct
    extra = {"runtime": f.runtime, "ops": f.ops, "scenario": f.sc.name, "nodes": len(f.expected) + 1,
             "processes": len(f.children), "composition": f.composition, "duration_s": f.duration,
             # sim time over wall time between the first and the final step the launcher saw
             "real_time_factor": f.sim_flown / f.wall_fly if f.wall_fly > 0 else None,
             "flight_wall_s": round(f.wall_fly, 3),
             "discovery_s": round(f.discovery_s, 3),
             "late_clock_steps": _late_steps(f.clock.log_path) if f.clock is not None else None,
             "messages_per_s": round(taken / f.wall_fly, 1) if taken and f.wall_fly > 0 else None,
             "node_warnings": warn_counts, "malformed_samples": malformed, "cpu_pct_per_process": cpu,
             "cpu_pct_per_node_mean": (round(sum(v for k, v in cpu.items() if k != "/clock")
                                             / max(1, len(f.expected)), 2) if cpu else None),
             "rates_hz": {"physics": rates.physics_hz, "control": f.monitor.rate_hz,
                          "leader_reference": rates.leader_hz, "formation": rates.formation_hz},
             "agreement_reference": "offline simulation of the graph (graph_metrics.simulate_graph): same "
                                    "rates, same node functions, same node parameters",
             "record": str(f.record) if f.record else None, "recording_missing_final": f.recording_missing,
             **f.net.metrics(graph)}
    if f.faults or (f.supervisor is not None and (f.supervisor.restarts or f.supervisor.crashes)):
        from .fault_report import fault_metrics_for
        extra.update(fault_metrics_for(f, graph, offline))
    elif f.supervisor is not None:
        extra.update({"faults": [], "restarts": {}, "crashes": 0})
    metrics = gm.write_outputs(f.out_dir, graph, offline, extra)
    if not f.quiet:
        keys = ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m", "leader_tracking_rms_m",
                "settle_time_s", "agreement", "real_time_factor")
        print(json.dumps({k: metrics.get(k) for k in keys}, indent=2))
        if f.faults:
            from .fault_report import fault_table
            print(fault_table(metrics))
        if f.net.wall:
            net = {k: metrics["network"][k] for k in ("link", "pose_age_ms", "delivered_fraction")}
            print(json.dumps({"network": net,
                              "partitions": metrics["partitions"]}, indent=2))
        print(f"tsquad launch: wrote {f.out_dir / 'metrics.json'}" + (f" and {f.record}" if f.record else ""),
              file=sys.stderr)


def samples_taken(log_text: str) -> int:
    """Samples the nodes of a process took from DDS, from their shutdown lines (standalone runtime:
    ``inputs: N samples taken on K subscriptions``; 0 on rclpy, which does not count them)."""
    import re
    return sum(int(n) for n in re.findall(r"inputs: (\d+) samples taken on", log_text))


def malformed_counts(log_text: str) -> dict:
    """{topic: dropped malformed samples} from a node's shutdown diagnostic (standalone runtime:
    ``input diagnostics: dropped malformed samples: /quad1/odom: 12 (last: ...); ...``)."""
    import re
    out: dict = {}
    for line in re.findall(r"input diagnostics: dropped malformed samples: (.*)", log_text):
        for topic, n in re.findall(r"(?:^|; )(\S+): (\d+) \(last:", line):
            out[topic] = out.get(topic, 0) + int(n)
    return out


def _late_steps(log_path: Path) -> int | None:
    try:
        text = log_path.read_text(errors="replace")
    except OSError:
        return None
    import re
    m = re.findall(r"(\d+) late steps", text)
    return int(m[-1]) if m else None


def _write_pids(log_dir: Path, children) -> None:
    """logs/pids.json: {node: pid} of every child (for tests and for humans chasing a process)."""
    (log_dir / "pids.json").write_text(json.dumps({c.spec.fqn: c.pid for c in children}, indent=1))


def cpu_seconds(pid: int, missing: float = 0.0) -> float:
    """User + system CPU seconds of a process (Linux /proc; ``missing`` for a process that is gone
    or elsewhere). The launcher's CPU figures and bench/graph.py's start-up CPU use it."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            parts = f.read().rsplit(")", 1)[1].split()
        return (int(parts[11]) + int(parts[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return missing
