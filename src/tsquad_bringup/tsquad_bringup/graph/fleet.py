"""The fleet description: every node process of a formation flight, for every way of starting it.

``fleet_nodes`` lists, per vehicle, ``dynamics_node`` and ``controller_node`` and the
``leader_node`` (vehicle 0) or a ``formation_node`` (followers), plus ``markers_node``: their
package, executable, name, namespace (``/quadK``), params files (``config/*.yaml``, in the order
``--params-file`` applies them) and per-node parameters. ``tsquad launch`` (``launcher``) starts
them as processes, ``launch/formation.launch.py`` turns the same list into ``launch_ros``
``Node`` actions, and the offline simulation of the graph (``graph.metrics.simulate_graph``)
reads each node's parameters from it — so the three cannot drift apart.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tsquad_msgs_py.params_file import node_parameters


@dataclass
class NodeSpec:
    name: str
    namespace: str
    module: str
    params_files: list
    #: ROS package and executable (``ros2 run PACKAGE EXECUTABLE``), for the launch file
    package: str = ""
    executable: str = ""
    params: dict = field(default_factory=dict)
    sim_time: bool = True
    #: composed process: the (name, namespace) of the nodes it hosts (no __ns/__node remaps)
    hosts: list = field(default_factory=list)
    #: respawn policy (launch_ros names): start it again when it exits, after ``respawn_delay`` s
    respawn: bool = False
    respawn_delay: float = 0.0

    @property
    def nodes(self) -> list:
        return self.hosts or [(self.name, self.namespace)]

    @property
    def fqn(self) -> str:
        return (self.namespace.rstrip("/") + "/" + self.name) if self.namespace != "/" else "/" + self.name

    def argv(self) -> list[str]:
        a = [sys.executable, "-m", self.module, "--ros-args"]
        if not self.hosts:
            a += ["-r", f"__ns:={self.namespace}", "-r", f"__node:={self.name}"]
        for f in self.params_files:
            a += ["--params-file", str(f)]
        params = dict(self.params)
        if self.sim_time:
            params["use_sim_time"] = True
        for k, v in params.items():
            a += ["-p", f"{k}:={_yaml_value(v)}"]
        return a

    def parameters(self) -> dict:
        """What this node is given: its params files applied for its name, then ``params``."""
        out = node_parameters(self.params_files, self.fqn)
        out.update(self.params)
        if self.sim_time:
            out["use_sim_time"] = True
        return out

    def given(self, name: str, ns: str) -> dict:
        """What the hosted node ``(name, ns)`` of this process is given: ``parameters()`` for a
        process of one node; for a composed one, its params files for that node's name (the
        per-node overrides are written into one of them, ``graph.prepare.composed_node_params``)."""
        if not self.hosts:
            return self.parameters()
        return node_parameters(self.params_files, (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name)


def _yaml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(float(v))
    return str(v)


def fleet_nodes(sc, scenario_arg: str, ops: str, cfg: Path, plant: str = "nonlinear",
                composition: str = "none") -> list[NodeSpec]:
    """Every node process of the fleet (without the clock).

    ``composition``: ``none`` (one process per node), ``vehicle`` (one per vehicle),
    ``fleet`` (every vehicle node in one process) or ``split[:K]`` (the vehicles spread over K
    processes, default one per CPU core); the markers node is its own process."""
    quad, ctrl, fleet = cfg / "quadrotor.yaml", cfg / "controller.yaml", cfg / "fleet.yaml"
    nodes = cfg / "nodes"
    common = {"scenario": scenario_arg}
    if sc.notes.get("followers_override"):
        common["followers"] = int(sc.n)
    if sc.notes.get("starts"):
        common["starts"] = sc.notes["starts"]
    specs = []
    starts = [sc.leader_start] + list(sc.follower_starts)
    for k in range(sc.n_vehicles):
        ns = f"/quad{k}"
        specs.append(NodeSpec("dynamics", ns, "tsquad_dynamics.dynamics_node",
                              [quad, fleet, nodes / "dynamics.yaml"], "tsquad_dynamics", "dynamics_node",
                              params={"initial_position": [float(v) for v in starts[k]],
                                      "initial_yaw": float(sc.leader_yaw), "plant": plant, "ops": ops}))
        specs.append(NodeSpec("controller", ns, "tsquad_controller.controller_node",
                              [quad, ctrl, fleet, nodes / "controller.yaml"], "tsquad_controller", "controller_node",
                              params={"ops": ops}))
        if k == 0:
            specs.append(NodeSpec("leader", ns, "tsquad_formation.leader_node",
                                  [fleet, nodes / "leader.yaml"], "tsquad_formation", "leader_node",
                                  params=dict(common)))
        else:
            specs.append(NodeSpec("formation", ns, "tsquad_formation.formation_node",
                                  [fleet, nodes / "formation.yaml"], "tsquad_formation", "formation_node",
                                  params=dict(common, index=k)))
    specs.append(NodeSpec("markers", "/", "tsquad_formation.markers_node", [fleet, nodes / "markers.yaml"],
                          "tsquad_formation", "markers_node", params=dict(common)))
    for s in specs:
        apply_respawn(s, cfg)
    if not composition or composition == "none":
        return specs
    if composition == "vehicle":
        groups = [[k] for k in range(sc.n_vehicles)]
    elif composition == "fleet":
        groups = [list(range(sc.n_vehicles))]
    elif composition.startswith("split"):          # split[:K]: K processes (default: one per core)
        k = int(composition.split(":")[1]) if ":" in composition else (os.cpu_count() or 2)
        groups = [list(map(int, g)) for g in np.array_split(np.arange(sc.n_vehicles), max(1, k)) if len(g)]
    else:
        raise ValueError(f"composition must be none, vehicle, fleet or split[:K], got {composition!r}")
    out = [specs[-1]]
    files = [quad, ctrl, fleet] + [nodes / f"{n}.yaml" for n in ("dynamics", "controller", "leader", "formation")]
    for g in groups:
        hosted = [(s.name, s.namespace) for s in specs[:-1] if int(s.namespace[5:]) in g]
        out.append(NodeSpec(f"composed_{g[0]}" + (f"_{g[-1]}" if len(g) > 1 else ""), "/",
                            "tsquad_bringup.composed_node", files, "tsquad_bringup", "composed_node",
                            params=dict(common, vehicles=g, ops=ops, plant=plant), hosts=hosted))
    return out


#: the launcher's default layout: one process per vehicle — the fastest layout that keeps the vehicles
#: isolated (a crash of one vehicle's process takes no other vehicle down); README "Benchmarks"
DEFAULT_COMPOSITION = "vehicle"
#: processes per core beyond which start-up (Python imports, DDS discovery of every pair of
#: participants) outgrows the launcher's discovery timeout on a laptop-class machine
PROCESSES_PER_CORE = 24


def process_count(n_vehicles: int, composition: str, cores: int | None = None) -> int:
    """Node processes of a fleet of ``n_vehicles`` in a layout (the clock included)."""
    cores = cores or os.cpu_count() or 2
    if composition == "vehicle":
        groups = n_vehicles
    elif composition == "fleet":
        groups = 1
    elif composition.startswith("split"):
        groups = min(n_vehicles, int(composition.split(":")[1]) if ":" in composition else cores)
    else:
        groups = 3 * n_vehicles
    return groups + 2                                       # + markers + clock


def layout_advice(n_vehicles: int, composition: str, cores: int | None = None) -> str | None:
    """What to run instead when a layout has more processes than this machine starts in time, or None."""
    cores = cores or os.cpu_count() or 2
    n = process_count(n_vehicles, composition, cores)
    if n <= PROCESSES_PER_CORE * cores:
        return None
    alt = [f"--composition vehicle ({process_count(n_vehicles, 'vehicle', cores)} processes, vehicles still isolated)"
           ] if composition == "none" else []
    alt.append(f"--composition split ({process_count(n_vehicles, 'split', cores)} processes, one per core; a crash "
               "takes that process's vehicles down)")
    return (f"{n} node processes on {cores} cores is more than this machine starts quickly "
            f"(~{PROCESSES_PER_CORE} per core); use " + " or ".join(alt) + ", or fewer --followers")


RESPAWN_FILE = "respawn.yaml"


def respawn_policy(cfg: Path, fqn: str) -> tuple[bool, float]:
    """(respawn, respawn_delay) of node ``fqn`` from ``config/respawn.yaml`` (no file or section:
    no respawn); ConfigError names a malformed value."""
    from tsquad_msgs_py.params_file import ConfigError
    path = Path(cfg) / RESPAWN_FILE
    if not path.is_file():
        return False, 0.0
    got = node_parameters([path], fqn)
    respawn, delay = got.get("respawn", False), got.get("respawn_delay", 0.0)
    if not isinstance(respawn, bool):
        raise ConfigError(path, f"{fqn}.respawn", f"must be true or false, got {respawn!r}")
    if isinstance(delay, bool) or not isinstance(delay, (int, float)) or not delay >= 0:
        raise ConfigError(path, f"{fqn}.respawn_delay", f"must be a number of seconds >= 0, got {delay!r}")
    return respawn, float(delay)


def apply_respawn(spec: NodeSpec, cfg: Path) -> NodeSpec:
    spec.respawn, spec.respawn_delay = respawn_policy(cfg, spec.fqn)
    return spec


def clock_spec(sc, cfg: Path, duration: float, n_clock_readers: int, rtf: float | None,
               references=None) -> NodeSpec:
    """The clock's process. ``references``: [(topic, period s)] it also waits for (``lockstep``);
    see :func:`lockstep_references`."""
    p = {"duration_s": float(duration), "expect_clock_subscribers": int(n_clock_readers),
         "lockstep_topics": [f"/quad{k}/cmd_wrench" for k in range(sc.n_vehicles)]}
    if references:
        p["lockstep_reference_topics"] = [t for t, _ in references]
        p["lockstep_reference_periods_s"] = [float(period) for _, period in references]
    if rtf is not None:
        p["real_time_factor"] = float(rtf)
    return NodeSpec("clock", "/", "tsquad_bringup.clock_node", [cfg / "nodes" / "clock.yaml"], "tsquad_bringup",
                    "clock_node", params=p, sim_time=False)


def lockstep_references(sc, rates) -> list:
    """[(topic, period s)] of the references the lock-step clock waits for: the leader's and each
    formation node's, when their period is a whole multiple of the step (else none: a period off the
    step grid would stall the steps its ticks skip). ``rates``: ``graph.metrics.GraphRates``."""
    out = []
    for k in range(sc.n_vehicles):
        hz = rates.leader_hz if k == 0 else rates.formation_hz
        steps = rates.odom_hz / hz if hz > 0 else 0.0          # steps per reference period
        if steps < 1 or abs(steps - round(steps)) > 1e-9:
            return []
        out.append((f"/quad{k}/reference", round(round(steps) / rates.odom_hz, 9)))
    return out


def clock_readers(specs: list[NodeSpec]) -> int:
    """/clock readers the graph will have: one per sim-time node (+1 own in dynamics) + the launcher."""
    return sum(2 if name == "dynamics" else 1 for s in specs if s.sim_time for name, _ in s.nodes) + 1
