"""Faults on a flying graph: one lock-step flight of the x case (leader + 3 followers, 58 s of sim time)
with six faults in turn, each in its own window, and the figures of metrics.json asserted against
issue #10's targets (docs/faults.md). The clock holds at each fault time until the launcher has
applied it, and at each respawn until the new process is up, so every fault lands on its step and
a respawned node is down for exactly its respawn_delay (1 s) of sim time, however loaded the machine.

The formation nodes fly with the spacing spring (``k_spacing`` 0.3, beyond the thesis: docs/formation.md);
"recovered" is every radial and spacing error under 5 cm.

* quad1's formation node killed at 10 s: its controller holds hover once its reference is 0.3 s old;
  respawned 1 s later, it is recovered within 5 s of the respawn;
* quad2's controller killed at 16 s: the plant's failsafe holds level after 0.3 s (altitude loss
  < 0.5 m); respawned 1 s later, recovered within 5 s of the respawn;
* quad3's controller frozen at 23.5 s for 1 s: the failsafe holds, and it resumes without a jump
  (its stale backlog: ``test_frozen_backlog.py``);
* quad1 gone at 26 s: the others drop it after neighbour_timeout_s (1 s) and re-space for 2 followers
  (spacing error < 5 cm) within 10 s; the clock drops it from lock-step and the fleet flies on;
* quad1 restarted at 36 s: it re-enters where it was last seen, recovered within 10 s;
* the leader node killed at 48 s: the followers hold the formation around its last state (< 10 cm);
* the leader node restarted at 52 s: the followers follow it again within 0.3 s (its new writer's discovery),
  the formation recovered within 5 s;
* no collision in any window (min separation ≥ 0.5·min(R, d)), no crash, no process left, and the
  recording has every surviving vehicle's odometry at every tick.

On rclpy (CI's ROS 2 stage) the graph flies at about 0.2x real time here, so the 58 s plan would take
~5 min: that run flies a 28 s plan instead, one fault of each kind whose reaction crosses the runtime
between processes (a node killed and respawned: its peers' readers match the new writers; the leader
lost and back: the followers' discovery of its new writer), each with the same assertions; the tests of
the faults it leaves out skip there, with the reason (the standalone stage flies them all; the nodes'
reactions are the same code on both runtimes). ``TSQUAD_FAULTS_PLAN=short`` or ``full`` picks a plan
whatever the runtime.
"""
import json
import math
import os

import numpy as np
import pytest
from test_graph import _alive

RTF = 1.0
#: the full plan: seven faults in 58 s of sim time, each in its own window
FULL = dict(duration=58.0, faults=["kill:quad1/formation@10s", "kill:quad2/controller@16s",
                                   "stop:quad3/controller@23.5s+1s", "kill:quad1@26s", "restart:quad1@36s",
                                   "kill:quad0/leader@48s", "restart:quad0/leader@52s"],
            restarts={"/quad1/formation": 2, "/quad2/controller": 1, "/quad1/dynamics": 1,
                      "/quad1/controller": 1, "/quad0/leader": 1},
            actions=[10.0, 16.0, 23.5, 24.5, 26.0, 36.0, 48.0, 52.0],
            respawns=[("/quad1/formation", 11.0), ("/quad2/controller", 17.0)], never_gone=(0, 2, 3))
#: the rclpy plan (see above): the same windows for the faults it keeps, the leader's moved up to its
#: 18-20 s dwell (at rest, as at 48 s: killed mid-transition, at 17 s, the followers' momentum carried
#: them 16 cm from its last state, past the 10 cm target, which is for a leader lost at rest)
SHORT = dict(duration=28.0, faults=["kill:quad1/formation@10s", "kill:quad0/leader@18s", "restart:quad0/leader@22s"],
             restarts={"/quad1/formation": 1, "/quad0/leader": 1}, actions=[10.0, 18.0, 22.0],
             respawns=[("/quad1/formation", 11.0)], never_gone=(0, 1, 2, 3))
#: TSQUAD_FAULTS_PLAN=short|full picks one; else the runtime under test does
PLAN = {"short": SHORT, "full": FULL}.get(os.environ.get("TSQUAD_FAULTS_PLAN", ""),
                                          SHORT if os.environ.get("TSQUAD_RUNTIME") == "rclpy" else FULL)
DURATION, FAULTS = PLAN["duration"], PLAN["faults"]
R = 1.5
#: the spacing spring (beyond the thesis, docs/formation.md): with the law as printed a follower put back
#: at the wrong angle takes 7-12 s to re-space (docs/faults.md "Limits"), longer than the targets allow
K_SPACING = 0.3
MIN_SEP = 0.5 * min(R, 2 * R * math.sin(math.pi / 3))

pytestmark = [pytest.mark.long_flight, pytest.mark.timeout(420)]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    from tsquad_bringup.launcher import LaunchOptions, run_launch
    tmp = tmp_path_factory.mktemp("faults")
    out, rec = tmp / "out", tmp / "run.mcap"
    # the runtime under test (conftest: $TSQUAD_RUNTIME): this process's messages are bound to it
    code = run_launch(LaunchOptions("x", ops="original", duration=DURATION, runtime=os.environ["TSQUAD_RUNTIME"],
                                    record=str(rec), out=str(out), real_time_factor=RTF, quiet=True, faults=FAULTS,
                                    node_params={"formation": {"k_spacing": K_SPACING}}))
    logs = {p.name: p.read_text(errors="replace") for p in (out / "logs").glob("*.log")}
    assert code == 0, {k: v[-1500:] for k, v in logs.items()}
    m = json.loads((out / "metrics.json").read_text())
    return m, out, rec, logs, {f["spec"]: f for f in m["faults"]}


def _fault(flight, kind: str) -> dict:
    """The figures of this plan's fault that starts with ``kind`` (``kill:quad0/leader``); a skip, with
    the reason, for a fault that only the full plan flies."""
    got = [f for spec, f in flight[4].items() if spec.split("@")[0] == kind]
    if not got:
        pytest.skip(f"{kind}: flown by the full plan only (the standalone run); this run flies the short one")
    return got[0]


def test_no_crash_every_respawn_counted_and_nothing_left(flight):
    m, out, _, _, _ = flight
    assert m["crashes"] == 0, m["crash_details"]
    assert m["restarts"] == PLAN["restarts"]
    hist = json.loads((out / "logs" / "pids_history.json").read_text())
    assert len(hist) == 14 + sum(PLAN["restarts"].values()) and not [h for h in hist if _alive(h["pid"])]
    assert [a["t_s"] for a in m["fault_actions"]] == PLAN["actions"]       # on their steps
    n = len(PLAN["respawns"])
    assert [(r["node"], r["t_s"]) for r in m["respawns"][:n]] == PLAN["respawns"]
    assert (out / "faults.png").is_file() and (out / "faults.csv").is_file() and (out / "fault_errors.csv").is_file()
    assert len(m["faults"]) == len(FAULTS)


def test_no_collision_in_any_fault(flight):
    _, _, _, _, by = flight
    for spec, f in by.items():
        assert f["min_separation_m"] >= MIN_SEP, (spec, f["min_separation_m"])


def test_formation_node_killed_hover_hold_then_respawn_rejoins(flight):
    f = _fault(flight, "kill:quad1/formation")
    assert 0.25 <= f["detected_s"] <= 0.35          # its controller held once the reference was 0.3 s old
    assert f["restarted_s"] == pytest.approx(1.0)    # respawn_delay
    assert 1.0 < f["back_s"] <= 1.1                  # its first reference: the first tick after the respawn
    # recovered (radial and spacing errors < 5 cm) within 5 s of the respawn
    assert f["recovered_s"] is not None and f["recovered_s"] - f["restarted_s"] < 5.0, f


def _failsafe_hold_in_bounds(hold_s: float) -> bool:
    """The plant holds at its first tick more than ``command_timeout_s`` (0.3 s) after the last command
    it took, stamped by the plant's own /clock. That command answers the step before the fault (the
    clock had it before it sent the fault's step) or the fault's step itself (answered before the
    signal landed), and the plant may take it after its next /clock (the clock sends that step as soon
    as it has the answer; seen on rclpy): stamped t_f - 0.01 ... t_f + 0.01, so the hold comes
    0.30 ... 0.32 s after the fault (10 ms ticks)."""
    return 0.30 - 1e-6 <= hold_s <= 0.32 + 1e-6


def test_controller_killed_failsafe_holds_altitude_and_respawn_recovers(flight):
    f = _fault(flight, "kill:quad2/controller")
    assert _failsafe_hold_in_bounds(f["reactions"]["failsafe_hold"])
    assert f["restarted_s"] == pytest.approx(1.0)
    # its first command answers the step after the hold: the clock waits for a respawned vehicle at once;
    # the plant stamps it by its own /clock, which the clock's next step (sent once the clock has the
    # answer) can reach first: one step later (seen on rclpy)
    assert 1.01 - 1e-6 <= f["reactions"]["failsafe_recovered"] <= 1.02 + 1e-6
    assert f["reactions"]["lockstep_readmit"] == pytest.approx(1.01, abs=1e-6)
    assert f["altitude_loss_m"] < 0.5, f
    assert f["recovered_s"] is not None and f["recovered_s"] - f["restarted_s"] < 5.0, f


def test_frozen_controller_failsafe_then_resumes(flight):
    f = _fault(flight, "stop:quad3/controller")
    assert _failsafe_hold_in_bounds(f["reactions"]["failsafe_hold"])
    # it answers once it runs again (after the 1 s freeze, itself a hold of the clock): at the latest the
    # step after the hold, which the clock waits for; earlier if a command of its backlog, young enough
    # for the plant's gate, lands first (the plant stamps by its own /clock, which may lag one 10 ms step)
    assert 1.0 - 0.01 - 1e-9 <= f["reactions"]["failsafe_recovered"] <= 1.02 + 1e-9
    assert f["reactions"]["lockstep_readmit"] == pytest.approx(1.01, abs=1e-6)
    assert f["altitude_loss_m"] < 0.05


def test_vehicle_gone_others_drop_it_and_respace_then_it_reenters(flight):
    logs = flight[3]
    gone, back = _fault(flight, "kill:quad1"), _fault(flight, "restart:quad1")
    assert gone["reactions"]["member_lost"] == pytest.approx(1.0, abs=0.03)    # neighbour_timeout_s
    assert gone["reactions"]["lockstep_drop"] <= 0.02                          # the fleet flew on
    assert gone["respaced_s"] is not None and gone["respaced_s"] < 10.0, gone
    assert back["back_s"] is not None and back["back_s"] < 0.1
    assert back["reactions"]["lockstep_readmit"] == pytest.approx(0.01, abs=1e-6)   # the step after the hold
    assert back["recovered_s"] is not None and back["recovered_s"] < 10.0, back
    for k in (2, 3):
        assert logs[f"quad{k}_formation.log"].count("member_lost /quad1") == 1


def test_leader_gone_followers_hold_the_formation_around_its_last_state(flight):
    f = _fault(flight, "kill:quad0/leader")
    assert f["reactions"]["leader_lost"] <= 0.25                # its reference went stale (odom_timeout_s 0.2 s)
    assert "leader_gone" in [e["kind"] for e in flight[0]["fault_events"]]
    assert f["hold_radial_error_m"] < 0.10 and f["hold_drift_m"] < 0.10, f


def test_leader_back_followers_follow_it_again(flight):
    f = _fault(flight, "restart:quad0/leader")
    # its first reference after the hold: the followers' readers match the new writer on their own
    # side of discovery, and a reader that matches after the first samples waits for the writer's next
    # heartbeat (0.02-0.05 s, once 0.18 s on rclpy); bound: the reference's staleness window
    # (odom_timeout_s 0.2 s) plus one 0.1 s heartbeat, far inside leader_timeout_s (2 s)
    assert f["reactions"]["leader_back"] <= 0.2 + 0.1
    assert f["recovered_s"] is not None and f["recovered_s"] < 5.0, f
    assert f["min_separation_m"] >= MIN_SEP


def test_recording_keeps_every_surviving_vehicle_without_a_gap(flight):
    _, _, rec, _, _ = flight
    from mcap.reader import make_reader
    stamps = {k: [] for k in range(4)}
    with open(rec, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(topics=[f"/quad{k}/odom" for k in range(4)]):
            stamps[int(channel.topic[5])].append(message.publish_time)
    ticks = int(DURATION * 100) + 1
    for k in PLAN["never_gone"]:                 # never gone: the flight is there from start to end
        s = np.unique(np.asarray(stamps[k]) // 10_000_000)
        assert s[0] == 0 and s[-1] == ticks - 1, (k, s[0], s[-1])
        # every tick, in lock-step or out of it (its controller dead or frozen: the clock does not wait
        # for it, and the plant catches up a /clock that skipped ticks tick by tick)
        assert s.size == ticks and np.diff(s).max() == 1, (k, s.size, int(np.diff(s).max()))
    assert np.unique(np.asarray(stamps[0]) // 10_000_000).size == ticks     # the leader: never out of lock-step
    if 1 not in PLAN["never_gone"]:
        s1 = np.unique(np.asarray(stamps[1]) // 10_000_000)
        assert s1.size < ticks                   # quad1's gap is its absence
