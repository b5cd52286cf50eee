"""The fault decisions without processes: specs, lock-step set, the plant's failsafe, members and leader,
and the fault figures — each against numbers from the spec (docs/faults.md) or the physics."""
import math

import numpy as np
import pytest

from tsquad_bringup.faults import spec as F
from tsquad_bringup.graph.lockstep import LockstepSet

pytestmark = pytest.mark.standalone_only   # no runtime under test, or the standalone one pinned


# --- specs --------------------------------------------------------------------------------------------
def test_specs_parse_into_kind_target_time_and_duration():
    f = F.parse_fault("stop:quad1/controller@10s+2.5s")
    assert (f.kind, f.vehicle, f.node, f.at_s, f.duration_s, f.end_s) == ("stop", 1, "controller", 10.0, 2.5, 12.5)
    g = F.parse_fault("kill:quad2@15")
    assert (g.kind, g.target, g.node, g.duration_s) == ("kill", "quad2", None, None)


@pytest.mark.parametrize("spec, needle", [
    ("kill:quad2", "KIND:TARGET@T"), ("explode:quad2@3s", "unknown kind 'explode'"),
    ("kill:drone2@3s", "not quadK"), ("kill:quad1/brain@3s", "unknown node 'brain'"),
    ("stop:quad1/controller@3s", "needs a duration"), ("kill:quad1@3s+2s", "takes no duration"),
    ("partition:quad1/controller@3s+1s", "not a node"), ("kill:quad1@-3s", "finite number >= 0"),
    ("kill:quad1@soon", "not a number of seconds"),
])
def test_a_bad_spec_is_refused_naming_it(spec, needle):
    with pytest.raises(F.FaultSpecError) as ei:
        F.parse_fault(spec)
    assert needle in str(ei.value) and spec.split("@")[0] in str(ei.value)


def test_validation_against_the_fleet_and_the_order_of_events():
    nodes = {0: ["dynamics", "controller", "leader"], 1: ["dynamics", "controller", "formation"]}
    ok = F.collect_faults(["restart:quad1@22s", "kill:quad1@15s"])
    assert [f.kind for f in ok] == ["kill", "restart"]          # time order
    F.validate(ok, nodes, 40.0)
    for specs, needle in ((["restart:quad1@5s"], "restarts nothing"), (["kill:quad0/formation@5s"], "no formation"),
                          (["kill:quad1@5s", "kill:quad1@6s"], "already down"), (["kill:quad3@5s"], "no vehicle quad3"),
                          (["stop:quad1/controller@39s+2s"], "after the flight")):
        with pytest.raises(F.FaultSpecError, match=needle):
            F.validate(F.collect_faults(specs), nodes, 40.0)


def test_faults_file_entries_and_errors_name_the_file_and_entry(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("faults:\n  - kill:quad2@15s\n  - {kind: stop, target: quad1/controller, at_s: 10, duration_s: 2}\n")
    got = F.load_faults_file(p)
    assert [(f.kind, f.target, f.at_s, f.duration_s) for f in got] == [("kill", "quad2", 15.0, None),
                                                                        ("stop", "quad1/controller", 10.0, 2.0)]
    p.write_text("faults:\n  - kill:quad2@15s\n  - {kind: stop, target: quad1/controller}\n")
    with pytest.raises(F.FaultSpecError, match=r"f\.yaml, entry 1"):
        F.load_faults_file(p)


def test_schedule_expands_stop_and_partition_and_local_hosts_refuse_partition():
    s = F.FaultSchedule(F.collect_faults(["stop:quad1/formation@5s+2s", "kill:quad2@6s"]))
    assert [(a.op, a.t_s) for a in s.due(5.0)] == [("stop", 5.0)]
    assert [(a.op, a.t_s) for a in s.due(7.5)] == [("kill", 6.0), ("cont", 7.0)]
    with pytest.raises(F.FaultSpecError, match="partition needs --hosts netns"):
        F.check_hosts(F.collect_faults(["partition:quad1@3s+1s"]), F.LocalHosts())
    with pytest.raises(F.FaultSpecError, match="partition needs --hosts netns"):
        F.LocalHosts().cut("quad1")


# --- lock-step ----------------------------------------------------------------------------------------
def test_lockstep_drops_a_silent_topic_and_readmits_it_when_it_answers_again():
    from tsquad_bringup.graph.lockstep import READMIT_STEPS
    ls = LockstepSet(["/a", "/b"])
    ls.answer("/a", 10)
    ls.answer("/b", 10)
    assert ls.waiting_for(20) == ["/a", "/b"]
    ls.answer("/a", 20)
    assert ls.drop_late(20) == ["/b"] and ls.waiting_for(20) == []
    t = 20
    for _ in range(10):                      # /b answers only every 5th step (a watchdog): stays out
        t += 10
        ls.answer("/a", t)
        if t % 50 == 0:
            ls.answer("/b", t)
        assert ls.readmit(t) == [] and ls.waiting_for(t + 10) == ["/a"]
    got = []
    for _ in range(READMIT_STEPS):           # answering every step again: back in after READMIT_STEPS
        t += 10
        ls.answer("/a", t)
        ls.answer("/b", t)
        got += ls.readmit(t)
    assert got == ["/b"] and ls.waiting_for(t + 10) == ["/a", "/b"]


def test_after_a_hold_the_topics_dropped_before_it_are_waited_for_again_at_once():
    """A respawned controller's first answer must land on its step whatever wall time it takes, so the
    clock waits for it at the step after the hold (not READMIT_STEPS answers later); a topic dropped
    during the hold (its node just killed) is not re-added, and one already active is untouched."""
    ls = LockstepSet(["/a", "/b", "/c"])
    for k in ("/a", "/b", "/c"):
        ls.answer(k, 10)
    ls.answer("/a", 20)
    ls.answer("/c", 20)
    assert ls.drop_late(20) == ["/b"]
    before_hold = ls.dropped
    ls.answer("/a", 30)
    assert ls.drop_late(30) == ["/c"]                # killed during the hold at 30
    assert ls.readmit_all(before_hold) == ["/b"]
    assert ls.waiting_for(40) == ["/a", "/b"] and ls.dropped == ["/c"]
    assert ls.readmit_all(["/a"]) == []


def test_a_reference_is_waited_for_at_its_own_period_whatever_its_phase():
    """A 20-unit topic on a 10-unit step: its first tick (one period after 0) is waited for, not the
    step before it; then at every step the answer of its latest tick, on even or (a node restarted
    mid-flight) odd steps; one that stops is dropped and re-admitted after READMIT_STEPS steps."""
    from tsquad_bringup.graph.lockstep import READMIT_STEPS
    ls = LockstepSet(["/cmd"], {"/ref": 20}, step=10)
    assert ls.topics == ["/cmd", "/ref"]
    assert ls.waiting_for(0) == ["/cmd"] and ls.waiting_for(10) == ["/cmd"]     # no tick of /ref before 20
    assert ls.waiting_for(20) == ["/cmd", "/ref"]
    ls.answer("/ref", 20)
    assert "/ref" not in ls.waiting_for(20) and "/ref" not in ls.waiting_for(30)
    assert "/ref" in ls.waiting_for(40)
    ls.answer("/ref", 50)                    # restarted: ticks on odd steps now
    for t in (50, 60):
        assert "/ref" not in ls.waiting_for(t)
    assert "/ref" in ls.waiting_for(70)
    assert ls.drop_late(70) == ["/cmd", "/ref"]
    got, t = [], 70
    for _ in range(2 * READMIT_STEPS):       # answering at its period again: back in
        t += 10
        if t % 20 == 10:
            ls.answer("/ref", t)
        got += ls.readmit(t)
    assert got == ["/ref"]


# --- the plant's failsafe --------------------------------------------------------------------------
def test_failsafe_holds_position_then_descends_at_its_rate_and_ends_on_a_command():
    from tsquad_dynamics.failsafe import CommandFailsafe, FailsafeConfig
    from tsquad_dynamics.params import QuadParams
    from tsquad_dynamics.plant import HeldInputPlant
    p = QuadParams()
    plant = HeldInputPlant(p)
    cfg = FailsafeConfig(command_timeout_s=0.3, hold_s=2.0, descent_m_s=0.3)
    fs = CommandFailsafe(p, cfg)
    x = np.zeros(12)
    x[[6, 8, 10]] = (1.0, 2.0, 3.0)
    x[[7, 9]] = (0.4, -0.2)                  # moving when its controller goes silent
    fs.command(0)
    events, z = {}, {}
    for k in range(1, 1001):                 # 10 s at 100 Hz
        t = k * 10_000_000
        u, ev = fs.step(t, x)
        if ev:
            events[ev] = t / 1e9
        if u is not None:
            plant.set_command(u)
        x = plant.advance(x, 0.002, 5)
        z[k] = x[10]
    assert events["hold"] == pytest.approx(0.31)            # first tick after 0.3 s without a command
    assert events["descend"] == pytest.approx(2.31)
    assert abs(z[230] - 3.0) < 0.01                          # held its altitude while holding
    rate = (z[800] - z[600]) / 2.0                           # then descends at the configured rate
    assert rate == pytest.approx(-0.3, abs=0.01)
    assert np.hypot(x[7], x[9]) < 0.01 and abs(x[0]) < 0.01 and abs(x[2]) < 0.01   # stopped, level
    assert fs.command(10_010_000_000) == "recovered" and fs.step(10_020_000_000, x) == (None, None)


# --- members, keep clear, leader ---------------------------------------------------------------------
def _scenario():
    from tsquad_formation.scenario import load_scenario
    return load_scenario("x")


def test_a_silent_member_is_dropped_after_the_timeout_and_the_spacing_is_for_the_rest():
    from tsquad_formation.membership import Membership, MembershipConfig, respaced
    cfg = MembershipConfig(neighbour_timeout_s=1.0)
    m = Membership(1, 3, [2, 3], cfg)
    s = 10_000_000
    for k in range(0, 101):                   # both heard for 1 s
        m.heard(2, k * s, np.zeros(3))
        m.heard(3, k * s, np.ones(3))
        assert m.update(k * s + s) == []
    assert m.update(200 * s) == []            # /quad3 silent 0.99 s... still a member at exactly 1.0 s
    m.heard(2, 200 * s, np.zeros(3))
    assert m.update(201 * s + 1) == [("member_lost", 3)]
    assert m.alive == (1, 2) and m.size == 2
    sc = respaced(_scenario(), m.size)
    assert sc.spacing == pytest.approx(2 * sc.radius * math.sin(math.pi / 2)) and sc.sensing_range >= sc.spacing
    assert m.obstacles(201 * s, 200_000_000)[0] == pytest.approx(np.ones(3))   # kept clear of where it was
    late = m.obstacles(100 * s + 21 * 10 ** 9, 200_000_000)                  # ... for keep_clear_s only
    assert not any(np.allclose(o, 1.0) for o in late)
    m.heard(3, 202 * s, np.ones(3))
    assert m.update(203 * s) == [("member_back", 3)] and m.size == 3
    keep = Membership(1, 3, [2, 3], MembershipConfig(on_dropout="keep"))
    keep.update(0)
    keep.update(2 * 10 ** 9)
    assert keep.alive == (1,) and keep.size == 3


def test_every_follower_derives_the_same_members_from_the_same_poses():
    from tsquad_formation.membership import Membership, MembershipConfig
    cfg = MembershipConfig()
    views = {i: Membership(i, 4, [j for j in (1, 2, 3, 4) if j != i], cfg) for i in (1, 2, 4)}
    s = 20_000_000
    for k in range(200):                       # quad3 stops at k = 50; the others hear every pose
        for i, m in views.items():
            for j in (1, 2, 3, 4):
                if j != i and (j != 3 or k < 50):
                    m.heard(j, k * s, np.zeros(3))
            m.update(k * s + 10_000_000)
    assert {m.alive for m in views.values()} == {(1, 2, 4)}


def test_leader_lost_then_gone_then_back():
    from tsquad_formation.membership import LeaderWatch, MembershipConfig
    w = LeaderWatch(MembershipConfig(leader_timeout_s=2.0))
    x = np.zeros(12)
    x[[6, 7]] = (3.0, 0.5)
    assert w.update(0, x, None) == ("present", None)          # no reference yet: odometry is enough
    assert w.update(10, x, np.zeros(12)) == ("present", None)
    assert w.update(20, x, None) == ("lost", "leader_lost")    # its reference stopped
    assert w.update(2 * 10 ** 9 + 20, None, None) == ("lost", None)
    assert w.update(2 * 10 ** 9 + 30, None, None) == ("gone", "leader_gone")
    assert w.update(3 * 10 ** 9, x, np.zeros(12)) == ("present", "leader_back")


def test_lost_leader_formation_is_kept_around_its_last_state_at_rest_then_held():
    from tsquad_formation.membership import FollowerDecision, MembershipConfig
    sc = _scenario()
    dec = FollowerDecision(sc, 1, [2, 3], MembershipConfig(leader_timeout_s=1.0), 200_000_000)
    lead = np.zeros(12)
    lead[[6, 7, 10]] = (3.0, 0.8, 2.0)                         # moving at 0.8 m/s when lost
    own = np.zeros(12)
    own[[6, 8, 10]] = (3.0 - 0.75, -1.3, 2.0)
    nbs = {2: (0, own + 5.0), 3: (0, own - 5.0)}
    ref, _ = dec.reference(10_000_000, own, lead, np.zeros(12) + lead, nbs)
    assert ref[7] == pytest.approx(0.8)
    ref, ev = dec.reference(20_000_000, own, None, None, nbs)
    assert ("leader_lost", "leader") in ev and ref[7] == 0.0   # at rest around the last state
    r = np.linalg.norm(ref[[6, 8, 10]] - lead[[6, 8, 10]])
    assert abs(r - sc.radius) < abs(np.linalg.norm(own[[6, 8, 10]] - lead[[6, 8, 10]]) - sc.radius) + 1e-9
    held, ev = dec.reference(1_100_000_000, own, None, None, nbs)
    assert ("leader_gone", "leader") in ev
    assert held[[6, 8, 10]] == pytest.approx(ref[[6, 8, 10]]) and not held[[7, 9, 11]].any()


def test_keep_clear_pushes_away_from_a_silent_vehicles_last_position():
    from tsquad_formation.membership import FollowerDecision, MembershipConfig
    sc = _scenario()
    dec = FollowerDecision(sc, 1, [2], MembershipConfig(keep_clear_m=1.5), 200_000_000)
    lead = np.zeros(12)
    lead[[6, 10]] = (0.0, 2.0)
    own = np.zeros(12)
    own[[6, 8, 10]] = (1.5, 0.0, 2.0)                         # on the circle
    ghost = own.copy()
    ghost[8] = 0.6                                            # 0.6 m away, then silent
    dec.reference(10_000_000, own, lead, None, {2: (0, ghost)})
    ref, _ = dec.reference(400_000_000, own, lead, None, {2: (0, ghost)})   # silent 0.4 s: an obstacle
    assert ref[8] < -0.1                                      # pushed away (−y), not toward it


# --- the figures -------------------------------------------------------------------------------------------
def test_fault_figures_respace_recovery_and_separation():
    from tsquad_bringup.faults import metrics as fm
    R = 1.5
    t = np.arange(0, 10.0, 0.01)
    T = t.size
    pos = np.zeros((T, 4, 3))
    ang = {1: 0.0, 2: 2 * np.pi / 3, 3: 4 * np.pi / 3}
    present = np.ones((T, 4), dtype=bool)
    present[t >= 2.0, 2] = False                              # quad2 gone at 2 s
    for i, a in ang.items():
        pos[:, i, :2] = R * np.c_[np.cos(a + 0 * t), np.sin(a + 0 * t)]
    # quad3 moves from 240° to 180° (opposite quad1) between 3 s and 5 s
    s = np.clip((t - 3.0) / 2.0, 0, 1)
    a3 = 4 * np.pi / 3 - s * np.pi / 3
    pos[:, 3, :2] = R * np.c_[np.cos(a3), np.sin(a3)]
    fault = F.parse_fault("kill:quad2@2s")
    events = [{"t_s": 3.0, "kind": "member_lost", "subject": "/quad2", "text": "", "source": "/quad1/formation"}]
    figs, series = fm.measure([(fault, 2.0)], t, pos, present, R, 3, "respace", events)
    f = figs[0]
    assert f["detected_s"] == pytest.approx(1.0)
    assert series["members"][t < 2.0].min() == 3 and series["members"][t >= 2.0].max() == 2
    # spacing for 2 followers is 2R: the chord 2R sin(Δ/2) is within 5 cm of it once Δ > 159.3°, which
    # quad3 (moving 30°/s from 240°) reaches at 3 + 39/30 = 4.30 s, 2.30 s after the fault
    assert f["recovered_s"] == pytest.approx(2.30, abs=0.015)
    assert f["min_separation_m"] == pytest.approx(R, abs=1e-6)    # the leader–follower distance
    assert f["max_radial_error_m"] == pytest.approx(0.0, abs=1e-9)


# --- supervision (fake processes) ----------------------------------------------------------------------
class _FakeChild:
    pid_seq = 1000
    log_dir = None

    def __init__(self, spec):
        _FakeChild.pid_seq += 1
        self.spec, self.pid, self.rc, self.signals = spec, _FakeChild.pid_seq, None, []
        self.log_path = self.log_dir / f"{self.pid}.log"
        self.log_path.write_text("")                 # not up until it logs a record
        self.log_mark = 0

    def poll(self):
        return self.rc

    def signal(self, sig):
        import signal as S
        self.signals.append(sig)
        if sig == S.SIGKILL:
            self.rc = -9

    def tail(self):
        return ""


def _supervised(tmp_path, faults=()):
    from types import SimpleNamespace

    from tsquad_bringup.faults.supervisor import Supervisor
    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_formation.scenario import load_scenario
    from tsquad_msgs_py.params_file import config_dir
    sc = load_scenario("x")
    specs = fleet_nodes(sc, sc.path, "original", config_dir())
    _FakeChild.log_dir = tmp_path
    flight = SimpleNamespace(specs=specs, children=[_FakeChild(s) for s in specs], log_dir=tmp_path, monitor=None,
                             say=lambda text: None)
    return flight, Supervisor(flight, F.collect_faults(faults), child_factory=_FakeChild)


def _child(flight, fqn):
    return [c for c in flight.children if c.spec.fqn == fqn][-1]


def test_a_crash_is_counted_and_respawned_by_policy_and_a_fault_kill_is_not_a_crash(tmp_path):
    import signal as S
    flight, sup = _supervised(tmp_path, ["kill:quad1/controller@5s", "stop:quad3/formation@6s+1s"])
    assert sup.pause_times() == [5.0, 6.0, 6.0 + 1.0]          # the kill, its respawn (1 s later), stop, cont
    _child(flight, "/quad2/formation").rc = 1                  # crashes on its own: respawn (wall delay 1 s)
    assert sup.poll(1.0) is None and sup.crashes[0]["node"] == "/quad2/formation"
    sup.pending = [(0.0, p[1], p[2]) for p in sup.pending]     # its respawn_delay has passed
    assert sup.poll(1.1) is None and sup.restarts == {"/quad2/formation": 1}
    assert sup.poll(5.0) is None and S.SIGKILL in _child(flight, "/quad1/controller").signals
    assert sup.poll(5.5) is None and len(sup.crashes) == 1     # the fault's exit is no crash, no wall respawn
    assert "/quad1/controller" not in sup.restarts
    sup.poll(6.0)                                               # planned respawn at 6.0 (5 + respawn_delay 1)
    assert sup.restarts["/quad1/controller"] == 1 and sup.holding  # the clock waits for it to come up
    assert _child(flight, "/quad3/formation").signals[-1] == S.SIGSTOP
    _child(flight, "/quad0/dynamics").rc = -11                  # no respawn policy: the flight ends
    assert sup.poll(6.5) == 1 and sup.crashes[-1]["node"] == "/quad0/dynamics"


def test_a_killed_vehicle_stays_down_until_restarted_where_it_was_last_seen(tmp_path):
    from types import SimpleNamespace
    flight, sup = _supervised(tmp_path, ["kill:quad2@3s", "restart:quad2@8s"])
    x = np.zeros(12)
    x[[6, 8, 10, 4]] = (4.0, 1.5, 2.0, 0.3)
    last = {2: x}               # the monitor's newest state of each vehicle it has seen (quad2 at 2.99 s)
    flight.monitor = SimpleNamespace(last_state=last.get,
                                     create_publisher=lambda *a: SimpleNamespace(publish=lambda m: None))
    sup.poll(3.0)
    assert sup.poll(3.5) is None and sup.restarts == {} and not sup.crashes   # no respawn of a vehicle gone
    sup.poll(8.0)
    assert sup.restarts == {"/quad2/dynamics": 1, "/quad2/controller": 1, "/quad2/formation": 1}
    assert _child(flight, "/quad2/dynamics").spec.params["initial_position"] == [4.0, 1.5, 2.0]
    assert _child(flight, "/quad2/dynamics").spec.params["initial_yaw"] == pytest.approx(0.3)


def test_a_respawned_plant_or_controller_is_up_only_once_its_compiled_code_is_ready(tmp_path):
    """The clock's hold for a respawn ends at supervisor._up: endpoints matched, and for a plant or a
    controller also the compiled code loaded (its first lock-step answer waits for it; numba took 3 s
    after a respawn on a slow VM, and the clock dropped the vehicle after 1 s without an answer)."""
    from types import SimpleNamespace

    from tsquad_bringup.faults.supervisor import _up
    from tsquad_msgs_py.nodekit import MATCHED_MARK, READY_MARK

    def child(name, *lines):
        log = tmp_path / f"{name}.log"
        log.write_text("".join(f"[INFO] [1.0] [quad1.{name}]: {ln}\n" for ln in lines))
        return SimpleNamespace(spec=SimpleNamespace(name=name), log_path=log, log_mark=0)

    for name in ("dynamics", "controller"):
        assert not _up(child(name, "started", f"{MATCHED_MARK}: /quad1/odom"))
        assert not _up(child(name, "started", f"{READY_MARK}: the plant"))
        assert _up(child(name, f"{READY_MARK}: x", f"{MATCHED_MARK}: /quad1/odom"))
    assert _up(child("formation", f"{MATCHED_MARK}: /quad0/odom"))       # loads nothing compiled
