"""Formation scenarios: ``config/scenarios/*.yaml`` (ROS 2 params files) and their validation.

A scenario fixes everything a formation flight needs: the fleet (n followers, their
start positions), the geometry (R, d = 2R sin(π/n), sensing range D ≥ d), the
potential-field gains (k_att, k_rep, τ), the setpoint step limit, the rates and the
leader's reference trajectory. Every error names the file and the field.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tsquad_dynamics.model import DX, DY, DZ, PSI, X, Y, Z
from tsquad_msgs_py.param_spec import ParamSpec
from tsquad_msgs_py.param_table import declare_table
from tsquad_msgs_py.params_file import ConfigError, load_fields

from .formation_metrics import WINDOW_START_S
from .offsets import FEEDFORWARD_MODES, LAWS
from .potentials import formation_spacing
from .trajectories import GroundToGround, SineTrajectory, WaypointTrajectory

__all__ = [
    "THESIS_CASES", "Scenario", "load_scenario", "safe_start_separation", "random_follower_starts", "STARTS",
    "STARTS_HELP", "formation_follower_starts", "with_overrides", "leader_reference",
    "leader_reference_accel", "declare_scenario", "ground_flight", "SCENARIO_PARAMS"
]


#: the four thesis cases (§5.4.1 a–d), shipped as config/scenarios/<name>.yaml
THESIS_CASES = ("x", "xy", "xyz", "sine")


@dataclass(frozen=True)
class Scenario:
    """One formation flight. Positions in m, times in s, rates in Hz."""

    name: str
    path: str
    n: int
    radius: float
    spacing: float                  # d = 2R sin(π/n), eq. 5.6
    sensing_range: float            # D ≥ d
    k_att: float
    k_rep: float
    tau: float
    max_step: float                 # setpoint step limit, m
    use_yaw: bool                   # eq. 5.13: ψ as a 4th component of P
    feedforward: str                # "state" (eq. 5.3) or "reference"
    planar: bool                    # formation_plane: horizontal (True) or free 3-D (False)
    formation_rate_hz: float
    record_rate_hz: float
    leader_start: np.ndarray        # (3,)
    leader_yaw: float               # rad
    follower_starts: np.ndarray     # (n, 3)
    trajectory: WaypointTrajectory | SineTrajectory
    duration: float                 # s
    seed: int = 0
    notes: dict = field(default_factory=dict)
    #: spacing spring (beyond the thesis, docs/formation.md "Spacing spring"): the two nearest sensed
    #: followers farther than d attract with this gain; 0 = the law as printed
    k_spacing: float = 0.0
    #: ``starts`` of the file (``auto`` unless it says ``ground``) and the ground flight's settings:
    #: climb_rate_m_s, height_m (None: the leader's start altitude), descent_rate_m_s, touchdown_m_s, tail_s
    starts: str = "auto"
    ground_settings: dict = field(default_factory=dict)
    #: the offset law (docs/formation.md "Anchored law"): ``thesis`` = §5 as printed, ``anchored`` = evaluated
    #: at the follower's own slot and filtered with the time constant ``anchor_time_s`` (s); None (no
    #: ``law`` key in the file): the flight's default — the printed law, unless the offline command's
    #: default (config/experiments.yaml ``formation.law`` for ``tsquad formation``) says otherwise
    law: str | None = None
    anchor_time_s: float = 1.0

    @property
    def n_vehicles(self) -> int:
        return self.n + 1

    @property
    def from_ground(self) -> bool:
        """True for a flight from the ground to the ground (``starts: ground``)."""
        return isinstance(self.trajectory, GroundToGround)


def load_scenario(path_or_name: str | os.PathLike) -> Scenario:
    """Read and validate a scenario given as a path or a name in ``config/scenarios``.

    Raises ``ConfigError`` (message ``<file>: <field>: <problem>``) for a missing file,
    unknown keys, non-finite or out-of-range values, n < 1, R ≤ 0, d > D, or a flight
    that ends before the steady-state metrics window starts (``WINDOW_START_S``, plus
    one recording period so the window holds at least one sample).
    """
    f = load_fields(path_or_name, "scenarios")
    path = f.path
    name = f.str("name", Path(path).stem)
    n = f.int("followers", lo=1)
    radius = f.float("radius_m", positive=True)
    d = formation_spacing(n, radius)
    D = f.float("sensing_range_m", positive=True)
    if d > D:
        raise f.error("sensing_range_m", f"must be >= d = 2R sin(pi/n) = {d:.4g} m (R = {radius:g}, n = {n}), "
                      f"got {D:g}")
    k_att = f.float("k_att", positive=True)
    k_rep = f.float("k_rep", positive=True)
    tau = f.float("tau", positive=True)
    k_spacing = f.float("k_spacing", 0.0, nonnegative=True)
    law = f.str("law", choices=LAWS) if f.has("law") else None
    anchor_time_s = f.float("anchor_time_s", 1.0, positive=True)
    max_step = f.float("max_setpoint_step_m", positive=True)
    use_yaw = f.bool("use_yaw_in_potential", False)
    ff = f.str("follower_feedforward", "state", choices=FEEDFORWARD_MODES)
    planar = f.str("formation_plane", "free", choices=("free", "horizontal")) == "horizontal"
    rate = f.float("formation_rate_hz", 100.0, positive=True, hi=1000.0)
    rec = f.float("record_rate_hz", 50.0, positive=True, hi=1000.0)
    seed = f.int("random_seed", 0, lo=0)
    start = f.array("leader.start_m", (3,))
    yaw = f.float("leader.yaw_rad", 0.0)
    hover = f.float("leader.hover_s", nonnegative=True)
    kind = f.str("leader.trajectory", choices=("waypoints", "sine"))
    traj = _trajectory(f, kind, start, hover)
    tail = f.float("tail_s", 0.0, nonnegative=True)
    file_starts = f.str("starts", "auto", choices=STARTS)
    ground = _ground_settings(f)
    starts = _follower_starts(f, n, start, radius, d, seed)
    f.finish()
    duration = traj.duration + tail
    _check_duration(f, kind, traj, hover, tail, rec)
    return Scenario(name=name, path=str(path), n=n, radius=radius, spacing=d, sensing_range=D, k_att=k_att,
                    k_rep=k_rep, tau=tau, max_step=max_step, use_yaw=use_yaw, feedforward=ff, planar=planar,
                    formation_rate_hz=rate, record_rate_hz=rec, leader_start=start, leader_yaw=yaw,
                    follower_starts=starts, trajectory=traj, duration=duration, seed=seed, k_spacing=k_spacing,
                    starts=file_starts, ground_settings=ground, law=law, anchor_time_s=anchor_time_s)


def _trajectory(f, kind: str, start: np.ndarray, hover: float) -> WaypointTrajectory | SineTrajectory:
    """The leader's reference from the ``leader.*`` fields of ``f``: waypoints (m) or a sine
    (amplitude m, ω rad/s, phase rad; its offset makes r(hover) = ``start`` (3,) m: no jump)."""
    if kind == "waypoints":
        wps = f.array("leader.waypoints_m", (None, 3)) if not _flat3(f, "leader.waypoints_m") else \
            f.array("leader.waypoints_m", (None,)).reshape(-1, 3)
        if wps.shape[0] < 1:
            raise f.error("leader.waypoints_m", "needs at least one waypoint")
        return WaypointTrajectory(start, wps, hover, f.float("leader.transition_s", positive=True),
                                  f.float("leader.dwell_s", nonnegative=True))
    amp = f.array("leader.sine.amplitude_m", (3,), nonnegative=True)
    omega = f.array("leader.sine.omega_rad_s", (3,), nonnegative=True)
    phase = f.array("leader.sine.phase_rad", (3,))
    offset = start - amp * np.sin(phase)
    return SineTrajectory(amp, omega, phase, offset, hover, f.float("leader.sine.duration_s", positive=True))


def _follower_starts(f, n: int, leader_start: np.ndarray, radius: float, d: float, seed: int) -> np.ndarray:
    """The followers' starts (n, 3) m: ``followers_start_m`` (3 n numbers), else random ones
    around the leader (``random_follower_starts``)."""
    if not f.has("followers_start_m"):
        return random_follower_starts(n, leader_start, radius, d, seed)
    starts = f.array("followers_start_m", (None,))
    if starts.size != 3 * n:
        raise f.error("followers_start_m", f"expected {n} positions (3 numbers each) for followers = {n}, "
                      f"got {starts.size} numbers")
    return starts.reshape(n, 3)


def _check_duration(f, kind: str, traj, hover: float, tail: float, rec: float) -> None:
    """ConfigError naming the field to lengthen if the flight (trajectory + tail, s) ends before the
    metrics window starts (``WINDOW_START_S``) plus one recording period (``rec`` Hz)."""
    duration = traj.duration + tail
    need = WINDOW_START_S + 1.0 / rec
    if duration >= need:
        return
    if kind == "waypoints":
        field_, how = "leader.dwell_s", (f"leader.hover_s {hover:g} + {len(traj.waypoints)} waypoint(s) x "
                                         f"(leader.transition_s {traj.transition_s:g} + leader.dwell_s "
                                         f"{traj.dwell_s:g}) + tail_s {tail:g}")
    else:
        field_, how = "leader.sine.duration_s", (f"leader.hover_s {hover:g} + leader.sine.duration_s "
                                                 f"{traj.duration - hover:g} + tail_s {tail:g}")
    raise f.error(field_, f"the flight lasts {duration:g} s ({how}) but the metrics window starts at "
                  f"t = {WINDOW_START_S:g} s: it must last at least {need:g} s (window start + one "
                  f"record period); lengthen the trajectory or tail_s")


def _ground_settings(f) -> dict:
    """The take-off and landing keys of a scenario file (all optional): ``takeoff.climb_rate_m_s`` (0.5),
    ``takeoff.height_m`` (the leader's start altitude), ``landing.descent_rate_m_s`` (0.5),
    ``landing.touchdown_speed_m_s`` (0.1, at most 0.3) and ``landing.tail_s`` (3 s on the ground after)."""
    return {"climb_rate_m_s": f.float("takeoff.climb_rate_m_s", 0.5, positive=True),
            "height_m": f.float("takeoff.height_m", positive=True) if f.has("takeoff.height_m") else None,
            "descent_rate_m_s": f.float("landing.descent_rate_m_s", 0.5, positive=True),
            "touchdown_m_s": f.float("landing.touchdown_speed_m_s", 0.1, nonnegative=True, hi=0.3),
            "tail_s": f.float("landing.tail_s", 3.0, nonnegative=True)}


def _flat3(f, name: str) -> bool:
    v = f.params.get(name)
    return isinstance(v, list) and all(not isinstance(e, list) for e in v)


def safe_start_separation(radius: float, d: float) -> float:
    """Least distance between two random start positions (and from the leader), m: 0.75·min(R, d)."""
    return 0.75 * (min(radius, d) if d > 0 else radius)


def random_follower_starts(n: int, centre: np.ndarray, radius: float, d: float, seed: int = 0,
                           min_sep: float | None = None) -> np.ndarray:
    """Seeded random start positions (n, 3) in the leader's horizontal plane.

    Uniform over the annulus max(0.5R, min_sep) ≤ ρ ≤ 1.5R around ``centre`` (3,), so no
    start is closer than ``min_sep`` (default ``safe_start_separation``) to the leader,
    and no two closer than ``min_sep`` to each other. Deterministic for a given seed.
    Raises ``ValueError`` if they do not fit.
    """
    centre = np.asarray(centre, dtype=float)
    sep = safe_start_separation(radius, d) if min_sep is None else float(min_sep)
    rho2_lo = max(0.25, (sep / radius) ** 2)
    if rho2_lo >= 2.25:
        raise ValueError(f"min_sep = {sep:.3g} m leaves no room in the annulus out to 1.5R = {1.5 * radius:.3g} m")
    rng = np.random.default_rng(seed)
    cell = sep if sep > 0 else radius
    grid: dict[tuple[int, int], list[int]] = {}
    out = np.empty((n, 3))
    k = 0
    tries = 0
    while k < n:
        tries += 1
        if tries > 200 * n + 10_000:
            raise ValueError(f"cannot place {n} followers {sep:.3g} m apart around the leader")
        rho = radius * math.sqrt(rng.uniform(rho2_lo, 2.25))
        ang = rng.uniform(0.0, 2.0 * math.pi)
        p = centre + np.array([rho * math.cos(ang), rho * math.sin(ang), 0.0])
        ci, cj = int(math.floor(p[0] / cell)), int(math.floor(p[1] / cell))
        ok = True
        for a in (ci - 1, ci, ci + 1):
            for b in (cj - 1, cj, cj + 1):
                for idx in grid.get((a, b), ()):
                    if np.linalg.norm(out[idx] - p) < sep:
                        ok = False
                        break
                if not ok:
                    break
            if not ok:
                break
        if ok:
            out[k] = p
            grid.setdefault((ci, cj), []).append(k)
            k += 1
    return out


STARTS = ("auto", "random", "formation", "ground")
"""Where ``with_overrides`` starts the followers: ``auto`` the file's starts at the file's follower
count and ``random`` otherwise; ``random`` (``random_follower_starts``); ``formation``
(``formation_follower_starts``); ``ground`` (``ground_flight``: every vehicle on the ground below the
file's starts, take-off, the scenario, landing)."""
STARTS_HELP = ("followers' starts: auto (the file's; seeded random ones when the follower count is changed), "
               "random, formation (a few cm from the formation's slots), or ground (every vehicle on the ground "
               "below its start: take off, fly the scenario, land)")
"""``STARTS`` described, for the ``starts`` node parameter and the ``--starts`` options."""


def formation_follower_starts(n: int, centre: np.ndarray, radius: float, d: float, seed: int = 0,
                              jitter: float | None = None) -> np.ndarray:
    """Seeded start positions (n, 3) near the formation's slots, in the leader's horizontal plane.

    Follower i (0-based) starts at the slot of the regular n-gon of radius ``radius`` (m) around
    ``centre`` (3,), at angle 2πi/n, moved by a seeded offset uniform in a disc of radius
    ``jitter`` (m; default 0.05·min(R, d), so no two starts are closer than 0.9·d and none is
    nearer the leader than R − jitter). The thesis's cases start this way, each follower a few cm
    from a slot (docs/formation.md, "Starts"): a flight from these starts measures how the
    formation is held, not how it is gathered from far. Deterministic for a given seed.
    """
    centre = np.asarray(centre, dtype=float)
    jitter = 0.05 * (min(radius, d) if d > 0 else radius) if jitter is None else float(jitter)
    if not (jitter >= 0 and math.isfinite(jitter)):
        raise ValueError(f"jitter must be a finite distance >= 0, got {jitter}")
    rng = np.random.default_rng(seed)
    ang = 2.0 * math.pi * np.arange(n) / max(n, 1)
    r = jitter * np.sqrt(rng.uniform(0.0, 1.0, n))
    a = rng.uniform(0.0, 2.0 * math.pi, n)
    out = np.empty((n, 3))
    out[:, 0] = centre[0] + radius * np.cos(ang) + r * np.cos(a)
    out[:, 1] = centre[1] + radius * np.sin(ang) + r * np.sin(a)
    out[:, 2] = centre[2]
    return out


def with_overrides(sc: Scenario, followers: int | None = None, radius: float | None = None,
                   starts: str = "auto") -> Scenario:
    """The scenario with another follower count and/or radius (the CLI's --followers/--radius).

    A different follower count replaces the file's start positions by seeded random
    ones (``random_follower_starts``), or ``starts="formation"`` by seeded ones a few cm from
    the formation's slots (``formation_follower_starts``), at any follower count; ``STARTS``
    lists the choices. d is recomputed; D is raised to keep D ≥ d in the file's proportion D/d
    (or 1.2 d when the file has n = 1). Replaced starts also make the formation horizontal
    (``planar``): they are in the leader's plane and there the regular n-gon is the only
    equilibrium.
    """
    n = sc.n if followers is None else int(followers)
    R = sc.radius if radius is None else float(radius)
    if n < 1:
        raise ConfigError(sc.path, "followers", f"must be >= 1, got {n}")
    if not (R > 0 and math.isfinite(R)):
        raise ConfigError(sc.path, "radius_m", f"must be > 0, got {R}")
    if starts not in STARTS:
        raise ConfigError(sc.path, "starts", f"must be one of {', '.join(STARTS)}, got {starts!r}")
    if starts == "ground" or (starts == "auto" and sc.starts == "ground"):
        air = with_overrides(replace(sc, starts="auto"), followers, radius, "auto")
        return ground_flight(air, followers is not None or radius is not None)
    kind = starts if starts != "auto" else ("file" if n == sc.n else "random")
    if kind == "file" and R == sc.radius:
        return sc
    d = formation_spacing(n, R)
    ratio = sc.sensing_range / sc.spacing if sc.spacing > 0 else 1.2
    D = max(ratio * d, 1e-6)
    if kind == "random":
        follower_starts = random_follower_starts(n, sc.leader_start, R, d, sc.seed)
    elif kind == "formation":
        follower_starts = formation_follower_starts(n, sc.leader_start, R, d, sc.seed)
    else:   # the file's start offsets scaled with the radius, so the geometry is the same
        follower_starts = sc.leader_start + (sc.follower_starts - sc.leader_start) * (R / sc.radius)
    notes = dict(sc.notes, followers_override=followers, radius_override=radius)
    if starts != "auto":        # the nodes are given it as a parameter (``fleet.fleet_nodes``)
        notes["starts"] = starts
    planar = sc.planar or kind != "file"
    return replace(sc, n=n, radius=R, spacing=d, sensing_range=D, follower_starts=follower_starts, planar=planar,
                   notes=notes)


def ground_flight(sc: Scenario, overridden: bool = False) -> Scenario:
    """``sc`` flown from the ground to the ground (``trajectories.GroundToGround``, ``sc.ground_settings``).

    Every vehicle starts at rest on the ground (z = 0) below its start position; the formation is
    horizontal (``planar``: the followers climb and land at the leader's altitude). The flight lasts
    the take-off, the scenario and the landing with its tail.
    """
    g = sc.ground_settings or {"climb_rate_m_s": 0.5, "height_m": None, "descent_rate_m_s": 0.5,
                               "touchdown_m_s": 0.1, "tail_s": 3.0}
    height = g["height_m"] if g["height_m"] is not None else float(sc.leader_start[2])
    if not height > 0:
        raise ConfigError(sc.path, "takeoff.height_m", f"must be > 0 (the leader's start altitude is {height:g} m)")
    traj = GroundToGround(sc.trajectory, height, g["climb_rate_m_s"], g["descent_rate_m_s"], g["touchdown_m_s"],
                          g["tail_s"])
    leader = np.array(sc.leader_start, dtype=float)
    leader[2] = 0.0
    fol = np.array(sc.follower_starts, dtype=float)
    fol[:, 2] = 0.0
    notes = dict(sc.notes, starts="ground")
    if overridden:
        notes.update(followers_override=sc.notes.get("followers_override"),
                     radius_override=sc.notes.get("radius_override"))
    return replace(sc, leader_start=leader, follower_starts=fol, trajectory=traj, duration=traj.duration,
                   planar=True, notes=notes, starts="ground")


def leader_reference(scenario: Scenario, t) -> np.ndarray:
    """The leader's reference state at time(s) ``t``: (12,) for scalar t, (T, 12) for (T,).

    Position and velocity from the trajectory, yaw ``leader.yaw_rad`` held, roll and pitch 0.
    """
    return leader_reference_accel(scenario, t)[0]


def leader_reference_accel(scenario: Scenario, t) -> tuple[np.ndarray, np.ndarray]:
    """:func:`leader_reference` and the trajectory's acceleration at ``t`` ((3,) or (T, 3), m/s²),
    from one evaluation of the trajectory (the leader node publishes both at each tick)."""
    pos, vel, acc = scenario.trajectory.evaluate(t)
    r = np.zeros(pos.shape[:-1] + (12,))
    r[..., [X, Y, Z]] = pos
    r[..., [DX, DY, DZ]] = vel
    r[..., PSI] = scenario.leader_yaw
    return r, acc


#: the parameters that pick a node's scenario (leader, formation and markers nodes, a composed process);
#: ``followers`` and ``radius_m`` default to the scenario file's values, the ones in force
SCENARIO_PARAMS = (
    ParamSpec("scenario", "x", "scenario name in config/scenarios or a path to a scenario file", read_only=True),
    ParamSpec("followers", 3, "number of followers n (a count other than the file's: the starts as `starts` says)",
              range=(1, 10000), read_only=True, derived="the scenario file's"),
    ParamSpec("radius_m", 1.5, "formation radius R; d = 2R sin(π/n) (eq. 5.6) and the sensing range follow",
              unit="m", range=(0.01, 1000.0), derived="the scenario file's"),
    ParamSpec("starts", "auto", STARTS_HELP, choices=STARTS, read_only=True),
)


def declare_scenario(node, table=SCENARIO_PARAMS) -> Scenario:
    """Declare ``table`` (``SCENARIO_PARAMS``, a node's flags on them) on a node and load the scenario:
    the file named by ``scenario``, then ``followers`` / ``radius_m`` declared with the file's values
    as defaults (what a parameter reads is the value in force), ``with_overrides`` for others.

    ``node``: anything with rclpy's ``declare_parameter``. A bad file or value raises ConfigError
    naming the file and field."""
    specs = {s.name: s for s in table}
    base = load_scenario(declare_table(node, [specs["scenario"]])["scenario"])
    v = declare_table(node, [specs[k] for k in ("followers", "radius_m", "starts")],
                      {"followers": base.n, "radius_m": base.radius})
    return with_overrides(base, v["followers"] if v["followers"] != base.n else None,
                          v["radius_m"] if v["radius_m"] != base.radius else None, v["starts"])
