"""Faults on a flying graph: one lock-step flight of the x case (leader + 3 followers, 50 s of sim time)
with six faults in turn, each given its own window, and the figures of metrics.json asserted against
issue #10's targets (docs/faults.md):

* quad1's formation node killed at 3 s, respawned by its policy: back within 5 s of the respawn;
* quad3's controller killed at 12 s, respawned: the plant's failsafe holds (altitude loss < 0.5 m),
  recovered within 5 s of the respawn;
* quad1's controller frozen at 20 s for 1.5 s: its stale backlog is dropped by the input gates;
* quad2 gone at 24 s: the others drop it after neighbour_timeout_s (1 s) and re-space for 2 followers
  (spacing error < 5 cm) within 10 s; the clock drops it from lock-step and the fleet flies on;
* quad2 restarted at 32 s: it re-enters where it was last seen and the formation of 3 recovers
  within 10 s of its return;
* the leader node killed at 42 s: the followers hold the formation around its last state (< 10 cm);
* no collision in any window (min separation ≥ 0.5·min(R, d)), no crash, no process left, and the
  recording has every surviving vehicle's odometry at every tick.
"""
import json
import math
import os

import numpy as np
import pytest

from test_graph import _alive

DURATION = 50.0
FAULTS = ["kill:quad1/formation@3s", "kill:quad3/controller@12s", "stop:quad1/controller@20s+1.5s",
          "kill:quad2@24s", "restart:quad2@32s", "kill:quad0/leader@42s"]
R = 1.5
MIN_SEP = 0.5 * min(R, 2 * R * math.sin(math.pi / 3))

pytestmark = [pytest.mark.long_flight, pytest.mark.timeout(420)]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    from tsquad_bringup.launcher import run_launch
    tmp = tmp_path_factory.mktemp("faults")
    out, rec = tmp / "out", tmp / "run.mcap"
    code = run_launch("x", ops="original", duration=DURATION, runtime="standalone", record=str(rec), out=str(out),
                      real_time_factor=1.0, quiet=True, faults=FAULTS)
    logs = {p.name: p.read_text(errors="replace") for p in (out / "logs").glob("*.log")}
    assert code == 0, {k: v[-1500:] for k, v in logs.items()}
    m = json.loads((out / "metrics.json").read_text())
    return m, out, rec, logs, {f["spec"]: f for f in m["faults"]}


def test_no_crash_every_respawn_counted_and_nothing_left(flight):
    m, out, _, _, _ = flight
    assert m["crashes"] == 0, m["crash_details"]
    assert m["restarts"] == {"/quad1/formation": 1, "/quad3/controller": 1, "/quad2/dynamics": 1,
                             "/quad2/controller": 1, "/quad2/formation": 1}
    hist = json.loads((out / "logs" / "pids_history.json").read_text())
    assert len(hist) == 14 + 5 and not [h for h in hist if _alive(h["pid"])]
    assert (out / "faults.png").is_file() and (out / "faults.csv").is_file() and (out / "fault_errors.csv").is_file()
    assert len(m["faults"]) == len(FAULTS)


def test_no_collision_in_any_fault(flight):
    _, _, _, _, by = flight
    for spec, f in by.items():
        assert f["min_separation_m"] >= MIN_SEP, (spec, f["min_separation_m"])


def test_formation_node_killed_hover_hold_then_respawn_rejoins(flight):
    f = flight[4]["kill:quad1/formation@3s"]
    assert f["restarted_s"] is not None
    # its controller held hover once the reference was reference_timeout_s (0.3 s) old
    assert 0.25 <= f["detected_s"] <= 0.35
    assert f["recovered_s"] is not None and f["recovered_after_restart_s"] < 5.0, f


def test_controller_killed_failsafe_holds_altitude_and_respawn_recovers(flight):
    f = flight[4]["kill:quad3/controller@12s"]
    assert f["reactions"]["failsafe_hold"] == pytest.approx(0.3, abs=0.06)   # command_timeout_s
    assert f["altitude_loss_m"] < 0.5
    assert f["reactions"]["failsafe_recovered"] > f["restarted_s"]        # the respawned controller's commands
    assert f["recovered_s"] is not None and f["recovered_after_restart_s"] < 5.0, f


def test_frozen_controller_backlog_is_dropped_by_the_gates(flight):
    _, _, _, logs, by = flight
    f = by["stop:quad1/controller@20s+1.5s"]
    assert f["reactions"]["failsafe_hold"] == pytest.approx(0.3, abs=0.06)
    # what it received while frozen is stale when it wakes (its odometry), or what it then sends is
    # (its commands, stamped with the stale odometry): a gate drops it, nothing acts on it
    stale = (logs["quad1_controller.log"] + logs["quad1_dynamics.log"]).count("stale stamp")
    assert stale >= 1
    assert "failsafe_recovered" in f["reactions"]
    assert f["min_separation_m"] >= MIN_SEP


def test_vehicle_gone_others_drop_it_and_respace_then_it_reenters(flight):
    m, _, _, logs, by = flight
    gone, back = by["kill:quad2@24s"], by["restart:quad2@32s"]
    assert gone["reactions"]["member_lost"] == pytest.approx(1.0, abs=0.05)    # neighbour_timeout_s
    assert "lockstep_drop" in gone["reactions"]                               # the fleet flew on
    assert gone["respaced_s"] is not None and gone["respaced_s"] < 10.0, gone
    assert back["detected_s"] is not None
    assert back["recovered_s"] is not None and back["recovered_s"] - back["detected_s"] < 10.0, back
    assert "lockstep_readmit" in back["reactions"]
    assert logs["quad1_formation.log"].count("member_lost /quad2") == 1


def test_leader_gone_followers_hold_the_formation_around_its_last_state(flight):
    f = flight[4]["kill:quad0/leader@42s"]
    assert f["reactions"]["leader_lost"] <= 0.25                # its reference went stale (odom_timeout_s 0.2 s)
    assert f["hold_radial_error_m"] < 0.10 and f["hold_drift_m"] < 0.10, f


def test_recording_keeps_every_surviving_vehicle_without_a_gap(flight):
    _, _, rec, _, _ = flight
    from mcap.reader import make_reader
    stamps = {k: [] for k in range(4)}
    with open(rec, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(topics=[f"/quad{k}/odom" for k in range(4)]):
            stamps[int(channel.topic[5])].append(message.publish_time)
    ticks = int(DURATION * 100) + 1
    for k in (0, 1, 3):                          # never gone: every tick of the flight is there
        s = np.unique(np.asarray(stamps[k]) // 10_000_000)
        assert s.size == ticks and s[0] == 0 and s[-1] == ticks - 1, (k, s.size)
    s2 = np.unique(np.asarray(stamps[2]) // 10_000_000)
    assert s2.size < ticks                       # quad2's gap is its absence
