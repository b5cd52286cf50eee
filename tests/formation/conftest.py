import dataclasses

import pytest

from tsquad_formation.scenario import load_scenario
from tsquad_formation.trajectories import WaypointTrajectory


@pytest.fixture(scope="session")
def hover_scenario():
    """The x case with the leader hovering at its start for ``duration`` s."""
    def make(duration=40.0, **kw):
        base = load_scenario("x")
        hover = WaypointTrajectory(base.leader_start, base.leader_start[None, :], 0.0, 1.0, duration - 1.0)
        return dataclasses.replace(base, trajectory=hover, duration=duration, **kw)
    return make


# 6 s: longer than the 5 s start of the metrics window (load_scenario rejects shorter flights)
VALID = """/**:
  ros__parameters:
    name: t
    followers: 3
    radius_m: 1.5
    sensing_range_m: 3.0
    k_att: 1.0
    k_rep: 1.0
    tau: 2.0
    max_setpoint_step_m: 0.5
    followers_start_m: [0.5, -1.4, 2.0, 0.1, 1.2, 2.0, 2.5, 0.2, 2.0]
    leader:
      start_m: [1.0, 0.0, 2.0]
      trajectory: waypoints
      hover_s: 1.0
      transition_s: 2.0
      dwell_s: 3.0
      waypoints_m: [2.0, 0.0, 2.0]
"""


@pytest.fixture
def scenario_text():
    return VALID
