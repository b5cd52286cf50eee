"""Delayed formation inputs: prediction to "now", the link model, and age statistics (docs/delay.md).

The thesis's law (docs/readings.md §5) reads the leader's state and reference and the
neighbours' positions as if they were instantaneous; across hosts every one of them is a
stamped message that arrives late, or not at all (docs/readings.md §6: communication delay
is the thesis's open question §6.2). This module holds, as plain functions with no ROS
import, what ``formation_node``, the offline fleet simulator (``comm_kernel`` compiles the
scalar functions below with numba) and the delay sweep share:

* the compensation ``predict``: every input extrapolated from its stamp s to the time t
  of the law's update, horizon h = t − s (s), clipped to [0, ``max_horizon``]:
  the leader's odometry with its world velocity and the acceleration of its two newest
  velocities (eq. D1: p̂ = p + v h + ½ a h²), the leader's reference with its velocity, its
  acceleration and the jerk of its two newest accelerations (eq. D2': p̂ = p + v h + ½ a h²
  + ⅙ j h³, v̂ = v + a h + ½ j h², ψ̂ = ψ + ψ̇ h), a neighbour's pose — which carries no
  velocity — with the secant velocity of its two newest stamped poses (eq. D3:
  v̂ = (p₁ − p₀)/(s₁ − s₀));
* the link model: each message of each link independently delayed by
  U[delay − jitter, delay + jitter] (clipped at 0) and lost with probability ``loss``;
* per-input age statistics (receive time − stamp) and the delivered fraction, and the one
  shutdown line ``formation_node`` prints them in (``format_age_line`` / ``parse_age_line``).
"""
from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, replace

import numpy as np

from tsquad_msgs_py.params_file import ConfigError

__all__ = [
    "COMPENSATIONS", "extrapolate", "extrapolate_jerk", "secant_velocity", "clip_horizon", "POS3", "VEL3",
    "predict_state", "predict_reference", "predict_leader", "predict_leader_reference", "predict_pose", "CommSettings",
    "graph_comm_settings", "link_delays", "AgeStats", "delivered_fraction", "AGE_LINE", "format_age_line",
    "parse_age_line", "merge_age_summaries", "with_compensation"
]


#: values of ``formation.delay_compensation``
COMPENSATIONS = ("none", "predict")

#: where a bad comm setting is reported (ConfigError's "file")
_WHERE = "communication settings"


# --- prediction (scalar-or-array functions: numba compiles them for comm_kernel) ----------------
def extrapolate(p, v, a, h):
    """Eq. D1/D2: p + v h + ½ a h² — position (m) from velocity v (m/s), acceleration a (m/s²)
    over the horizon h (s). Scalars or broadcastable arrays; a = 0 gives constant velocity."""
    return p + v * h + 0.5 * a * h * h


def extrapolate_jerk(p, v, a, j, h):
    """Eq. D2': p + v h + ½ a h² + ⅙ j h³ — eq. D2 with the jerk j (m/s³) as well."""
    return p + v * h + 0.5 * a * h * h + j * h * h * h / 6.0


def secant_velocity(p1, p0, s1, s0):
    """Eq. D3: (p1 − p0) / (s1 − s0), the velocity of a pose from its two latest samples
    (positions m, stamps s, s1 the newer); 0 when the stamps do not increase. Callers with
    wall-clock stamps pass them relative to s0 (``(s1 − s0)·1e-9, 0.0`` from integer ns): epoch
    seconds as float64 resolve only ~2e-7 s, which over a 20 ms span is a 1e-5 relative error."""
    if s1 > s0:
        return (p1 - p0) / (s1 - s0)
    return p1 * 0.0


def clip_horizon(h, max_horizon):
    """The prediction horizon h (s) clipped to [0, max_horizon]: a sample stamped in the
    future is not run backwards, a very old one is not extrapolated without bound."""
    if h < 0.0:
        return 0.0
    if h > max_horizon:
        return max_horizon
    return h


POS3 = (6, 8, 10)     # x, y, z in the 12-state (tsquad_dynamics.model)
VEL3 = (7, 9, 11)     # world velocities


def predict_state(state: np.ndarray, h: float, acc=None) -> np.ndarray:
    """Eq. D1: a copy of the 12-state (odometry: position and world velocity) moved by h (s):
    position by v h + ½ a h², velocity by a h (``acc`` (3,) m/s², None: 0); attitude kept."""
    out = np.array(state, dtype=float, copy=True)
    a = np.zeros(3) if acc is None else np.asarray(acc, dtype=float).reshape(3)
    v = out[list(VEL3)]
    out[list(POS3)] = extrapolate(out[list(POS3)], v, a, h)
    out[list(VEL3)] = v + a * h
    return out


def predict_reference(ref: np.ndarray, acc, h: float, jerk=None) -> np.ndarray:
    """Eq. D2': a copy of the 12-state reference moved by h (s): position by v h + ½ a h² + ⅙ j h³,
    velocity by a h + ½ j h², yaw by its rate × h. ``acc`` / ``jerk`` (3,) or None (0)."""
    out = np.array(ref, dtype=float, copy=True)
    a = np.zeros(3) if acc is None else np.asarray(acc, dtype=float).reshape(3)
    j = np.zeros(3) if jerk is None else np.asarray(jerk, dtype=float).reshape(3)
    v = out[list(VEL3)]
    out[list(POS3)] = extrapolate_jerk(out[list(POS3)], v, a, j, h)
    out[list(VEL3)] = extrapolate(v, a, j, h)
    out[4] = out[4] + out[5] * h
    return out


def _usable(items, t_ns):
    return [it for it in items if it[0] < t_ns]


def predict_leader(items, t_ns: int, max_horizon: float) -> np.ndarray | None:
    """Eq. D1 on the leader's odometry: the newest state of ``items`` (stamp-ordered
    [(stamp ns, 12-state)], only stamps < t_ns) moved to t_ns, its acceleration the secant of the
    two newest velocities (eq. D3 on velocities; odometry carries none). None without a sample."""
    usable = _usable(items, t_ns)
    if not usable:
        return None
    s1, x1 = usable[-1]
    acc = None
    if len(usable) >= 2:
        s0, x0 = usable[-2]
        acc = secant_velocity(np.asarray(x1, dtype=float)[list(VEL3)], np.asarray(x0, dtype=float)[list(VEL3)],
                              (s1 - s0) * 1e-9, 0.0)
    return predict_state(x1, clip_horizon((t_ns - s1) * 1e-9, max_horizon), acc)


def predict_leader_reference(items, acc_items, t_ns: int, max_horizon: float) -> np.ndarray | None:
    """Eq. D2' on the leader's reference: the newest of ``items`` ([(stamp ns, 12-state)], stamps
    < t_ns) moved to t_ns with its acceleration (``acc_items``: [(stamp ns, (3,))], the messages'
    ``accelerations[0]``, same stamps) and the jerk from the two newest accelerations."""
    usable = _usable(items, t_ns)
    if not usable:
        return None
    s1, r1 = usable[-1]
    accs = dict((s, a) for s, a in acc_items)
    a1 = accs.get(s1)
    jerk = None
    if a1 is not None and len(usable) >= 2 and usable[-2][0] in accs:
        s0 = usable[-2][0]
        jerk = secant_velocity(np.asarray(a1, dtype=float), np.asarray(accs[s0], dtype=float), (s1 - s0) * 1e-9, 0.0)
    return predict_reference(r1, a1, clip_horizon((t_ns - s1) * 1e-9, max_horizon), jerk)


def predict_pose(items, t_ns: int, max_horizon: float) -> np.ndarray | None:
    """Eq. D3 + D1: the newest pose of ``items`` (stamp-ordered [(stamp ns, 12-state)], as
    ``StampedHistory.items``; only stamps < t_ns count) with its position moved to t_ns by the
    secant velocity of the two newest; with one sample, held. None without a sample."""
    usable = _usable(items, t_ns)
    if not usable:
        return None
    s1, x1 = usable[-1]
    out = np.array(x1, dtype=float, copy=True)
    if len(usable) >= 2:
        s0, x0 = usable[-2]
        p1, p0 = out[list(POS3)], np.asarray(x0, dtype=float)[list(POS3)]
        v = secant_velocity(p1, p0, (s1 - s0) * 1e-9, 0.0)
        out[list(POS3)] = extrapolate(p1, v, 0.0, clip_horizon((t_ns - s1) * 1e-9, max_horizon))
    return out


# --- the link model -----------------------------------------------------------------------------
@dataclass(frozen=True)
class CommSettings:
    """Delays and losses on the formation inputs (each follower's view of the leader's odometry and
    reference and of the other followers' poses), per message and link independently.

    delay_s, jitter_s: one-way delay U[delay − jitter, delay + jitter] (s, clipped at 0);
    loss: probability a message never arrives; compensation: ``none`` | ``predict``;
    seed: of the draws; odom_hz / reference_hz / pose_hz: message rates of the leader's
    odometry, its reference and the followers' poses, formation_hz: the law's update rate
    (None: the scenario's) — the graph's rates (``graph_comm_settings``); timeout_s: an input
    older than this at the update is not used (formation_node ``odom_timeout_s``)."""

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    compensation: str = "none"
    seed: int = 0
    odom_hz: float = 100.0
    reference_hz: float = 50.0
    pose_hz: float = 50.0
    formation_hz: float | None = 50.0
    timeout_s: float = 0.2

    def __post_init__(self):
        for name in ("delay_s", "jitter_s", "timeout_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(_WHERE, name, f"must be a finite number >= 0, got {v!r}")
        if not (0.0 <= self.loss < 1.0):
            raise ConfigError(_WHERE, "loss", f"must be in [0, 1), got {self.loss!r}")
        if self.compensation not in COMPENSATIONS:
            raise ConfigError(_WHERE, "compensation", f"must be one of {COMPENSATIONS}, got {self.compensation!r}")
        for name in ("odom_hz", "reference_hz", "pose_hz", "formation_hz"):
            v = getattr(self, name)
            if v is None and name == "formation_hz":
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(_WHERE, name, f"must be > 0, got {v!r}")

    @property
    def impaired(self) -> bool:
        """True when a message can be late or lost (else only the rates differ from the ideal law)."""
        return self.delay_s > 0 or self.jitter_s > 0 or self.loss > 0

    def as_dict(self) -> dict:
        return asdict(self)


def graph_comm_settings(delay_s: float = 0.0, jitter_s: float = 0.0, loss: float = 0.0,
                        compensation: str = "none", seed: int = 0, timeout_s: float | None = None,
                        cfg=None) -> CommSettings:
    """``CommSettings`` at the graph's rates, read from the params files the nodes read
    (config/nodes/{dynamics,leader,formation}.yaml, config/fleet.yaml): odometry ``odom_rate_hz``,
    poses ``pose_rate_hz``, leader reference and law ``rate_hz``; the timeout is the tighter of
    formation_node's ``odom_timeout_s`` (age at the law's tick) and the input gate's
    ``max_stamp_age_s`` (age at receipt, which is never larger). ``timeout_s`` overrides both
    (on the graph: ``-p odom_timeout_s:=T -p max_stamp_age_s:=T`` for the formation nodes)."""
    from pathlib import Path

    from tsquad_msgs_py.params_file import config_dir, node_parameters

    base = Path(cfg) if cfg else config_dir()

    def params(name, ns, file=None):
        p = base / (file or f"nodes/{name}.yaml")
        return node_parameters([p], f"{ns}/{name}") if p.is_file() else {}
    d, lead, form = params("dynamics", "/quad1"), params("leader", "/quad0"), params("formation", "/quad1")
    if timeout_s is None:
        timeout_s = float(form.get("odom_timeout_s", 0.2))
        gate = float(params("formation", "/quad1", "fleet.yaml").get("max_stamp_age_s", 0.5))
        if gate > 0:
            timeout_s = min(timeout_s, gate)
    return CommSettings(delay_s=float(delay_s), jitter_s=float(jitter_s), loss=float(loss),
                        compensation=compensation, seed=int(seed),
                        odom_hz=float(d.get("odom_rate_hz", 100.0)), pose_hz=float(d.get("pose_rate_hz", 50.0)),
                        reference_hz=float(lead.get("rate_hz", 50.0)), formation_hz=float(form.get("rate_hz", 50.0)),
                        timeout_s=float(timeout_s))


def link_delays(shape, delay_s: float, jitter_s: float, loss: float, rng: np.random.Generator):
    """One draw per message: (delays (shape) s, lost (shape) bool). Delay U[delay − jitter,
    delay + jitter] clipped at 0 (netem's default uniform jitter); lost with probability loss.
    The delays are drawn first, then the losses, so the delays of a seed do not depend on loss."""
    shape = tuple(np.atleast_1d(shape)) if not isinstance(shape, tuple) else shape
    u = rng.random(shape)
    delays = np.maximum(0.0, delay_s + jitter_s * (2.0 * u - 1.0))
    lost = rng.random(shape) < loss if loss > 0 else np.zeros(shape, dtype=bool)
    return delays, lost


# --- age statistics and the shutdown line ----------------------------------------------------
class AgeStats:
    """Ages (receive time − stamp) and stamps of one input as received, for the shutdown line.

    ``record(stamp_ns, receive_ns)`` per sample (at most ``cap`` kept: memory stays bounded,
    about 16 B a sample); ``summary()`` -> {received, p50_ms, p99_ms, delivered_fraction}:
    percentiles of the ages, and received / expected where expected counts the stamps of the
    sender's period between the first and the last stamp received (period = the median gap
    between consecutive distinct stamps, which is one period as long as loss < 50 %)."""

    def __init__(self, cap: int = 1_000_000):
        self.cap = cap
        self.ages: list[int] = []
        self.stamps: list[int] = []
        self.dropped_records = 0

    def record(self, stamp_ns: int, receive_ns: int) -> None:
        if len(self.ages) >= self.cap:
            self.dropped_records += 1
            return
        self.ages.append(int(receive_ns) - int(stamp_ns))
        self.stamps.append(int(stamp_ns))

    def summary(self) -> dict:
        n = len(self.ages)
        if n == 0:
            return {"received": 0, "p50_ms": None, "p99_ms": None, "delivered_fraction": None}
        a = np.asarray(self.ages, dtype=float) * 1e-6
        return {"received": n, "p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)),
                "delivered_fraction": delivered_fraction(self.stamps)}


def delivered_fraction(stamps_ns) -> float | None:
    """Distinct stamps received / stamps the sender published between the first and last received
    (period: median gap of the sorted distinct stamps); None with fewer than 3 distinct stamps."""
    s = np.unique(np.asarray(stamps_ns, dtype=np.int64))
    if s.size < 3:
        return None
    period = float(np.median(np.diff(s)))
    if period <= 0:
        return None
    expected = int(round((s[-1] - s[0]) / period)) + 1
    return float(min(1.0, s.size / expected))


AGE_LINE = "pose age diagnostics:"


def format_age_line(stats: dict) -> str:
    """One line ``pose age diagnostics: <topic>: received N p50_ms A p99_ms B delivered F; …``
    from {topic: AgeStats}; a value that cannot be computed is written ``nan``."""
    def f(v, fmt):
        return "nan" if v is None else format(v, fmt)
    parts = []
    for topic, st in stats.items():
        s = st.summary()
        parts.append(f"{topic}: received {s['received']} p50_ms {f(s['p50_ms'], '.3f')} "
                     f"p99_ms {f(s['p99_ms'], '.3f')} delivered {f(s['delivered_fraction'], '.4f')}")
    return AGE_LINE + " " + "; ".join(parts)


_AGE_RE = re.compile(r"(\S+): received (\d+) p50_ms (\S+) p99_ms (\S+) delivered ([^;\s]+)")


def parse_age_line(log_text: str) -> dict:
    """{topic: {received, p50_ms, p99_ms, delivered_fraction}} from every ``pose age diagnostics``
    line of a log (a later line for the same topic replaces an earlier one; ``nan`` -> None)."""
    def num(v):
        x = float(v)
        return None if math.isnan(x) else x
    out = {}
    for line in re.findall(re.escape(AGE_LINE) + r" (.*)", log_text):
        for topic, n, p50, p99, frac in _AGE_RE.findall(line):
            out[topic] = {"received": int(n), "p50_ms": num(p50), "p99_ms": num(p99),
                          "delivered_fraction": num(frac)}
    return out


def merge_age_summaries(per_input: list[dict]) -> dict:
    """The fleet's ``pose_age_ms`` {p50, p99} and ``delivered_fraction`` from per-input summaries
    (``parse_age_line`` values of every formation node). Exact percentiles of the pooled ages
    need the samples; this takes the received-weighted mean of the p50s and the largest p99
    (conservative), and the received-weighted mean of the delivered fractions."""
    rows = [s for s in per_input if s.get("received") and s.get("p50_ms") is not None]
    if not rows:
        return {"pose_age_ms": {"p50": None, "p99": None}, "delivered_fraction": None}
    w = np.array([s["received"] for s in rows], dtype=float)
    p50 = float(np.sum(w * [s["p50_ms"] for s in rows]) / w.sum())
    p99 = float(max(s["p99_ms"] for s in rows))
    fr = [(s["received"], s["delivered_fraction"]) for s in rows if s.get("delivered_fraction") is not None]
    frac = float(sum(n * f for n, f in fr) / sum(n for n, _ in fr)) if fr else None
    return {"pose_age_ms": {"p50": p50, "p99": p99}, "delivered_fraction": frac}


def with_compensation(comm: CommSettings, compensation: str) -> CommSettings:
    return replace(comm, compensation=compensation)
