"""What the node graph is compared with: the offline simulation *of the graph*, and the metrics.

``simulate_graph`` runs, in one process and without any middleware, exactly what the
multi-process graph computes on a lock-step ``/clock``:

* tick k at t_k = k·T (T = 1/odom_rate, 10 ms): each vehicle's state x_k is published;
* the leader's reference r_0(t) is published at every multiple of the leader period
  (first at one period), each follower's reference at every multiple of the formation
  period from the fleet's states of the previous tick (inputs stamped strictly before
  t_k) with ``formation_node``'s ``membership.FollowerDecision`` (members, leader watch,
  then ``logic.follower_reference``);
* the controller answers x_k with ``ControllerLogic.command`` (latest reference stamped
  before t_k, else hover hold — ``controller_node``), u_k is held over [t_k, t_k+1) and
  the plant advances with ``dynamics_node.HeldInputPlant`` (RK4 at the physics rate).

The functions are the nodes' own, the rates come from the same params files
(``config/nodes/*.yaml``), so ``agreement`` (RMS distance between the graph's and this
simulation's positions at the same stamps) measures the middleware, not the model:
on the lock-step clock it is at the level of rounding, unless steps were late.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tsquad_dynamics.model import POS, PSI, VEL
from tsquad_formation.fleet_sim import SimResult, initial_state
from tsquad_formation.scenario import Scenario, leader_reference
from tsquad_msgs_py.params_file import Fields, config_dir, node_parameters


@dataclass(frozen=True)
class GraphRates:
    """Rates and timeouts of the graph (from config/nodes/*.yaml); Hz and s."""

    odom_hz: float = 100.0
    physics_hz: float = 500.0
    leader_hz: float = 50.0
    formation_hz: float = 50.0
    pose_hz: float = 50.0
    reference_timeout_s: float = 0.3
    formation_odom_timeout_s: float = 0.2

    @property
    def step_ns(self) -> int:
        return int(round(1e9 / self.odom_hz))


def _node_params(name: str, cfg: Path) -> dict:
    path = cfg / "nodes" / f"{name}.yaml"
    return node_parameters([path], f"/quad0/{name}") if path.is_file() else {}


def load_rates(cfg: Path | None = None, specs=None) -> GraphRates:
    """The graph's rates: from the fleet description's node parameters (``specs``: what each node
    is given, params files and overrides, as ``fleet.NodeSpec.parameters``), else from
    ``config/nodes/*.yaml`` as the nodes of vehicle 0 and 1 would read them."""
    if specs:
        by = {}
        for s in specs:
            for name, ns in s.nodes:
                if name not in by:          # the first node of each name (not every node's parameters)
                    by[name] = s.given(name, ns)
        d, c, lead, form = (by.get(k, {}) for k in ("dynamics", "controller", "leader", "formation"))
    else:
        cfg = Path(cfg) if cfg else config_dir()
        d, c = _node_params("dynamics", cfg), _node_params("controller", cfg)
        lead, form = _node_params("leader", cfg), _node_params("formation", cfg)
    return GraphRates(odom_hz=float(d.get("odom_rate_hz", 100.0)), physics_hz=float(d.get("physics_rate_hz", 500.0)),
                      leader_hz=float(lead.get("rate_hz", 50.0)), formation_hz=float(form.get("rate_hz", 50.0)),
                      pose_hz=float(d.get("pose_rate_hz", 50.0)),
                      reference_timeout_s=float(c.get("reference_timeout_s", 0.3)),
                      formation_odom_timeout_s=float(form.get("odom_timeout_s", 0.2)))


def membership_config(specs=None):
    """The formation nodes' ``MembershipConfig`` (from the fleet description's first formation node,
    else config/nodes/formation.yaml)."""
    from tsquad_formation.membership import MembershipConfig
    given = None
    for s in specs or ():
        for name, ns in s.nodes:
            if name == "formation" and given is None:
                given = s.given(name, ns)
    if given is None:
        given = _node_params("formation", config_dir())
    d = MembershipConfig()
    return MembershipConfig(**{k: type(getattr(d, k))(given.get(k, getattr(d, k)))
                               for k in ("neighbour_timeout_s", "on_dropout", "keep_clear_m", "keep_clear_s",
                                         "leader_timeout_s")})


def _fires(t_ns: int, rate_hz: float) -> bool:
    period = int(round(1e9 / rate_hz))
    return t_ns > 0 and t_ns % period == 0


def vehicle_controllers(sc: Scenario, ops: str, specs=None, skip_bad: bool = False) -> list:
    """One ``PDCController`` per vehicle, built from what its ``controller_node`` is given.

    With the fleet description (``specs``) each vehicle's controller reads the parameters of its
    own node — the params files for ``/quadK/controller`` (node-specific sections included) and
    the launcher's overrides — exactly as the node does; without, every vehicle gets the
    ``config/`` defaults of ``make_closed_loop(ops)``. Equal configurations share one controller.
    ``skip_bad``: a vehicle whose configuration does not build (a ``ValueError``: a bad parameter,
    no stabilising design) gets None instead of raising."""
    from tsquad_controller.closed_loop import make_closed_loop

    if not specs:
        ctrl = make_closed_loop(ops, plant="nonlinear", backend="numpy").controller
        return [ctrl] * sc.n_vehicles
    given = {}
    for s in specs:
        for name, ns in s.nodes:
            if name == "controller":
                given[ns] = s.given(name, ns) if not s.hosts else dict(s.given(name, ns), ops=s.params.get("ops", ops))
    cache: dict = {}
    out = []
    for k in range(sc.n_vehicles):
        values = given.get(f"/quad{k}", {})
        kind = values.get("control_law", "pdc")
        key = repr(sorted((n, v) for n, v in values.items()
                          if n.startswith(("quad.", "controller.")) or n in ("ops", "control_law", "control_rate_hz")))
        if key not in cache or kind == "pid":           # the PID has state: one per vehicle
            try:
                cache[key] = _controller(values, kind, ops, f"parameters of /quad{k}/controller")
            except ValueError:
                if not skip_bad:
                    raise
                cache[key] = None
        out.append(cache[key])
    return out


def _controller(values: dict, kind: str, ops: str, where: str):
    """``make_controller`` from one controller node's parameters (``vehicle_controllers``)."""
    from dataclasses import replace

    from tsquad_controller.baselines import make_controller
    from tsquad_controller.pdc import controller_config_from_fields
    from tsquad_dynamics.operating_points import load_operating_points
    from tsquad_dynamics.params import params_from_fields

    f = Fields({n: v for n, v in values.items() if n.startswith(("quad.", "controller."))}, where)
    cfg = controller_config_from_fields(f)
    if kind == "pid":
        cfg = replace(cfg, rate_hz=float(values.get("control_rate_hz", 100.0)))
    return make_controller(kind, params_from_fields(f), load_operating_points(values.get("ops", ops)), cfg)


def simulate_graph(sc: Scenario, ops: str = "original", duration: float | None = None,
                   rates: GraphRates | None = None, plant: str = "nonlinear", specs=None) -> SimResult:
    """The offline simulation of the graph (module doc); recorded at every tick.

    ``specs``: the fleet description the graph was launched from (``fleet.fleet_nodes``), so each
    vehicle's controller and the rates come from the same node parameters as the graph's."""
    import time

    from tsquad_controller.logic import ControllerLogic
    from tsquad_dynamics.plant import HeldInputPlant
    from tsquad_formation.membership import FollowerDecision

    rates = rates or load_rates(specs=specs)
    duration = sc.duration if duration is None else float(duration)
    ctrls = vehicle_controllers(sc, ops, specs)
    N = sc.n_vehicles
    step = rates.step_ns
    K = int(round(duration * 1e9 / step))
    sub = int(round(rates.physics_hz / rates.odom_hz))
    dt = 1.0 / rates.physics_hz
    plants = [HeldInputPlant(c.p, plant, ops) for c in ctrls]
    logic = [ControllerLogic(c, int(rates.reference_timeout_s * 1e9)) for c in ctrls]
    x = initial_state(sc)
    prev = None          # states of the previous tick (the leader's odometry "stamped before t_k")
    pose = None          # the followers' latest published pose (as states; only position and yaw are read)
    pose_every = max(1, int(round(rates.odom_hz / rates.pose_hz)))
    pose_t = 0
    lref_hist: list[tuple[int, np.ndarray]] = []
    f_timeout = int(rates.formation_odom_timeout_s * 1e9)
    mcfg = membership_config(specs)
    decide = {i: FollowerDecision(sc, i, [j for j in range(1, N) if j != i], mcfg, f_timeout) for i in range(1, N)}
    rec_pos, rec_vel, rec_yaw, rec_ref = (np.zeros((K + 1, N, 3)), np.zeros((K + 1, N, 3)),
                                          np.zeros((K + 1, N)), np.zeros((K + 1, N, 3)))
    t0 = time.perf_counter()
    for k in range(K + 1):
        t = k * step
        if _fires(t, rates.leader_hz):
            r0 = leader_reference(sc, t / 1e9)
            logic[0].refs.put(t, r0)
            lref_hist.append((t, r0))
            del lref_hist[:-4]
        if _fires(t, rates.formation_hz) and prev is not None and pose is not None:
            lr = next((r for s, r in reversed(lref_hist) if s < t and t - s <= f_timeout), None)
            _formation_tick(t, decide, logic, pose, pose_t, prev[0], lr)
        if (k + 1) % pose_every == 0:     # dynamics_node publishes pose on this tick (stamp t)
            pose, pose_t = x.copy(), t
        rec_pos[k], rec_vel[k], rec_yaw[k] = x[:, POS], x[:, VEL], x[:, PSI]
        prev, x = x, _control_tick(t, x, logic, plants, dt, sub, rec_ref[k])
    wall = time.perf_counter() - t0
    return SimResult(sc, str(ops), np.arange(K + 1) * step / 1e9, rec_pos, rec_vel, rec_yaw, rec_ref, wall)


def _formation_tick(t: int, decide: dict, logic: list, pose: np.ndarray, pose_t: int, leader: np.ndarray,
                    leader_ref) -> None:
    """Every follower's formation node at tick ``t`` (ns): from the followers' latest poses (N, 12),
    stamped ``pose_t``, the leader's odometry ``leader`` (12,) and its latest reference (None: timed
    out), its reference goes to its controller (``FollowerDecision``; none while it holds)."""
    n_vehicles = len(logic)
    for i in range(1, n_vehicles):
        nbs = {j: (pose_t, pose[j]) for j in range(1, n_vehicles) if j != i}
        ref, _ = decide[i].reference(t, pose[i], leader, leader_ref, nbs)
        if ref is not None:
            logic[i].refs.put(t, ref)


def _control_tick(t: int, x: np.ndarray, logic: list, plants: list, dt: float, sub: int,
                  rec_ref: np.ndarray) -> np.ndarray:
    """Every vehicle's controller at tick ``t`` (ns) on the states x (N, 12), then its plant over the
    tick (``sub`` steps of ``dt`` s with the command held); the references go to rec_ref (N, 3).
    Returns the states at the next tick (N, 12)."""
    new = np.empty_like(x)
    for v in range(len(logic)):
        u, _ = logic[v].command(x[v], t)
        ref, _ = logic[v].reference_for(x[v], t)
        rec_ref[v] = ref[POS]
        plants[v].set_command(u)
        new[v] = plants[v].advance(x[v], dt, sub)
    return new


def agreement(graph: SimResult, offline: SimResult) -> dict:
    """RMS / max distance (m) between the two position histories at common stamps."""
    ta = np.round(graph.t * 1e3).astype(np.int64)
    tb = np.round(offline.t * 1e3).astype(np.int64)
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    if common.size == 0:
        return {"agreement": float("nan"), "agreement_max_m": float("nan"), "agreement_samples": 0}
    d = np.linalg.norm(graph.pos[ia] - offline.pos[ib], axis=2)
    return {"agreement": float(np.sqrt(np.mean(d ** 2))), "agreement_max_m": float(d.max()),
            "agreement_samples": int(common.size)}


def _jsonable(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, float)):
            v = float(v)
            out[k] = v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
        elif isinstance(v, np.integer):
            out[k] = int(v)
        elif isinstance(v, dict):
            out[k] = _jsonable(v)
        else:
            out[k] = v
    return out


def write_outputs(out_dir: Path, graph: SimResult, offline: SimResult, extra: dict) -> dict:
    """What ``tsquad formation`` writes (its metrics keys, ``plots.plot_all``, ``trajectories.csv``,
    ``metrics.json`` via ``write_json``) for the graph's flight, plus ``agreement`` with the offline
    graph simulation, ``extra`` (timing, CPU, warnings) and ``graph_formation.png``."""
    from tsquad_formation.formation_metrics import formation_metrics

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sc = graph.scenario
    # formation_metrics' steady-state window starts at 5 s; a shorter run uses its second half
    # (formation_metrics raises on an empty window)
    win = min(5.0, 0.5 * float(graph.t[-1])) if graph.t.size else 0.0
    m = {"case": sc.name, "scenario": sc.name, "ops": graph.ops, "scenario_file": sc.path,
         **formation_metrics(graph, window_start=win)}
    m["sensing_range_m"] = sc.sensing_range
    m["k_att"], m["k_rep"], m["tau"], m["k_spacing"] = sc.k_att, sc.k_rep, sc.tau, sc.k_spacing
    m["metrics_window_start_s"] = win
    m["real_time_factor"] = extra.pop("real_time_factor", m.get("real_time_factor"))
    m.update(agreement(graph, offline))
    m["offline_graph_sim"] = {k: v for k, v in formation_metrics(offline, window_start=win).items()
                              if k in ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m",
                                       "leader_tracking_rms_m", "settle_time_s")}
    m.update(extra)
    try:   # the offline simulator's own plots and CSV, so both commands write the same files
        from tsquad_formation.experiment import write_csv
        from tsquad_formation.plots import plot_all
        m["plots"] = [p.name for p in plot_all(graph, m, out_dir)]
        write_csv(graph, out_dir / "trajectories.csv")
    except Exception as exc:  # noqa: BLE001 - a plotting problem must not lose the flight's metrics
        m["plots_error"] = f"{type(exc).__name__}: {exc}"
        N = graph.pos.shape[1]
        cols = ["t_s"] + [f"q{v}_{a}" for v in range(N) for a in ("x", "y", "z")]
        data = np.column_stack([graph.t, graph.pos.reshape(len(graph.t), -1)])
        np.savetxt(out_dir / "trajectories.csv", data, delimiter=",", header=",".join(cols), comments="",
                   fmt="%.6f")
    plot(out_dir, graph, offline)
    m.setdefault("plots", []).append("graph_formation.png")
    try:
        from tsquad_controller.results import write_json
        write_json(out_dir / "metrics.json", m)
    except ImportError:
        (out_dir / "metrics.json").write_text(json.dumps(_jsonable(m), indent=2) + "\n")
    return _jsonable(m)


def plot(out_dir: Path, graph: SimResult, offline: SimResult) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tsquad_formation.formation_metrics import formation_errors

    sc = graph.scenario
    fig, ax = plt.subplots(1, 2, figsize=(12, 5))
    for v in range(graph.pos.shape[1]):
        lbl = "leader" if v == 0 else f"follower {v}"
        ax[0].plot(graph.pos[:, v, 0], graph.pos[:, v, 1], label=f"{lbl} (graph)")
        ax[0].plot(offline.pos[:, v, 0], offline.pos[:, v, 1], "k:", lw=1)
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].set_title(f"{sc.name}: node graph (solid) vs offline graph sim (dotted)")
    ax[0].axis("equal")
    ax[0].legend(fontsize=7)
    radial, spacing = formation_errors(graph.pos, sc.radius, sc.spacing)
    ax[1].plot(graph.t, radial, lw=1)
    if spacing.size:
        ax[1].plot(graph.t, spacing, "--", lw=1)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("error [m]")
    ax[1].set_title("radial (solid) and adjacent-spacing (dashed) errors")
    ax[1].grid(True)
    fig.tight_layout()
    fig.savefig(Path(out_dir) / "graph_formation.png", dpi=110)
    plt.close(fig)
