"""clock_node's parameters, listed once (``param_spec.ParamSpec``; docs/parameters.md is made from
them). None changes in flight: the launcher gives the clock its topics and plan at start."""
from __future__ import annotations

from tsquad_msgs_py.nodekit import WARM_WAIT_S
from tsquad_msgs_py.param_spec import THREAD_PRIORITY, ParamSpec

CLOCK_PARAMS = (
    ParamSpec("rate_hz", 100.0, "sim-time step rate (step = 1/rate_hz)", unit="Hz", range=(1.0, 1e5)),
    ParamSpec("real_time_factor", 1.0, "sim seconds per wall second; 0: unpaced", range=(0.0, 1000.0)),
    ParamSpec("duration_s", 0.0, "stop after this much sim time; 0: never", unit="s", range=(0.0, 1e7)),
    ParamSpec("lockstep", True, "wait for every lock-step topic before the next step"),
    ParamSpec("lockstep_topics", [""], "topics (WrenchStamped) that answer each step; ['']: none"),
    ParamSpec("lockstep_reference_topics", [""], "topics (MultiDOFJointTrajectory: the formation and leader "
              "references) that answer at their own period; ['']: none"),
    ParamSpec("lockstep_reference_periods_s", [0.0], "their periods (whole multiples of the step), one per topic",
              unit="s", range=(0.0, 3600.0)),
    ParamSpec("lockstep_timeout_s", 1.0, "wall time to wait for a late answer; a topic still silent then is "
              "dropped from lock-step until it answers again", unit="s", range=(1e-3, 3600.0)),
    ParamSpec("first_step_timeout_s", WARM_WAIT_S + 10.0, "wall time the first step waits for its answers: each "
              f"plant and controller loads its compiled code first (at most {WARM_WAIT_S:g} s each, on a cold "
              "numba cache)", unit="s", range=(1e-3, 3600.0)),
    ParamSpec("expect_clock_subscribers", 0, "wait for this many /clock readers before the first step",
              range=(0, 100000)),
    ParamSpec("discovery_timeout_s", 30.0, "give up waiting for them after this long", unit="s",
              range=(0.0, 3600.0)),
    ParamSpec("pause_at_s", [-1.0], "sim times at which to hold the clock until a Clock message >= that time on "
              "/clock_resume (the launcher injecting a fault); < 0: none", unit="s", range=(-1.0, 1e7)),
    ParamSpec("pause_timeout_s", 180.0, "wall time to hold a pause at most", unit="s", range=(0.0, 1e5)),
    THREAD_PRIORITY,
)
