"""--hosts/--link/--partition/--clock without root: parsing, the path rule, the shaper's decisions,
the host layout, and the ground-truth / partition / pose-age measurement on flights whose answer
is known by construction."""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tsquad_bringup.net import hosts, netns
from tsquad_bringup.net import metrics as net_metrics
from tsquad_bringup.net.links import LinkSpec, Partition, SpecError, parse_links, parse_partitions, path_spec
from tsquad_bringup.net.shaper import ShaperCore, ShaperPlan, queue_rules
from tsquad_dynamics.state_record import ROW, StateRecord, read_state_record

RUNTIME = os.environ["TSQUAD_RUNTIME"]   # conftest: the runtime under test, which this process's messages use


# --- option parsing ---------------------------------------------------------------------------
def test_link_specs_common_then_per_host_override():
    links = parse_links(["delay=150ms,jitter=20ms,loss=10%", "quad2:loss=30%", "quad1:delay=0.2s"], 4)
    assert links["quad0"] == LinkSpec(0.150, 0.020, 0.10)
    assert links["quad2"] == LinkSpec(0.150, 0.020, 0.30)        # only loss overridden
    assert links["quad1"] == LinkSpec(0.200, 0.020, 0.10)
    assert set(links) == {"quad0", "quad1", "quad2", "quad3"}
    assert parse_links(None, 2) == {"quad0": LinkSpec(), "quad1": LinkSpec()}
    assert parse_links(["loss=0.25"], 1)["quad0"].loss == 0.25      # a fraction is accepted too


@pytest.mark.parametrize("value, words", [
    ("delay=fast", ["--link", "'delay'", "150ms"]),
    ("delay=150ms,loss=120%", ["--link", "'loss'", "between 0% and 100%"]),
    ("loss=ten", ["--link", "'loss'", "percentage"]),
    ("bandwidth=1Mbit", ["--link", "unknown field 'bandwidth'"]),
    ("quad9:loss=1%", ["--link", "unknown host 'quad9'"]),
    ("delay=10ms,jitter=20ms", ["'jitter'", "must not exceed 'delay'"]),
    ("delay", ["--link", "field=value"]),
    ("quad1:", ["--link", "no field"]),
])
def test_a_bad_link_spec_names_the_option_and_the_field(value, words):
    with pytest.raises(SpecError) as e:
        parse_links([value], 3)
    for w in words:
        assert w in str(e.value)


def test_partition_specs():
    assert parse_partitions(["quad1@25s+3s", "quad0@2500ms+0.5"], 3, 40.0) == [
        Partition("quad0", 2.5, 0.5), Partition("quad1", 25.0, 3.0)]
    assert Partition("quad1", 25.0, 3.0).end_s == 28.0
    for bad, words in (("quad1@25s", "HOST@START+LENGTH"), ("quad7@1s+1s", "unknown host 'quad7'"),
                       ("quad1@45s+1s", "'start'"), ("quad1@1s+0s", "'length'"), ("quad1@1x+1s", "'start'")):
        with pytest.raises(SpecError, match="--partition") as e:
            parse_partitions([bad], 3, 40.0)
        assert words in str(e.value)
    with pytest.raises(SpecError, match="overlap"):
        parse_partitions(["quad1@5s+3s", "quad1@7s+1s"], 3, 40.0)


def test_the_options_are_checked_together():
    for args, words in ((("local", None, ["delay=1ms"], None), "--link needs --hosts netns"),
                        (("local", None, None, ["quad1@1s+1s"]), "--partition needs --hosts netns"),
                        (("netns", "lockstep", None, None), "--clock lockstep cannot cross hosts"),
                        (("local", "wall", None, None, 3, 10.0, "fleet"), "--composition fleet")):
        a = list(args) + [3, 10.0][len(args) - 4:] if len(args) == 4 else list(args)
        with pytest.raises(SpecError) as e:
            hosts.resolve(*a)
        assert words in str(e.value)
    cfg = hosts.resolve("netns", None, ["delay=100ms,loss=10%"], ["quad1@5s+3s"], 3, 20.0)
    assert cfg.clock == "wall" and cfg.shaping                      # netns implies the wall clock
    assert hosts.resolve("local", None, None, None, 3, 20.0).clock == "lockstep"
    assert not hosts.resolve("netns", None, None, None, 3, 20.0).shaping


def test_without_root_netns_says_so_in_one_line_and_exits_2(tmp_path, monkeypatch, capsys):
    import dataclasses

    from tsquad_bringup.launcher import LaunchOptions, run_launch
    monkeypatch.setattr(hosts.os, "geteuid", lambda: 1000)
    netns_x = LaunchOptions("x", followers=2, duration=5, runtime=RUNTIME, out=str(tmp_path), hosts="netns")
    assert run_launch(netns_x) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs root" in err[0]
    # a bad spec is refused before anything starts, with exit 2 and the option named
    assert run_launch(dataclasses.replace(netns_x, links=["delay=1parsec"])) == 2
    assert "'delay'" in capsys.readouterr().err


# --- the path rule and the shaper's decisions ------------------------------------------------
def test_a_packet_gets_the_worse_of_its_two_ends_once():
    links = parse_links(["delay=150ms,jitter=20ms,loss=10%", "quad2:loss=30%"], 3)
    assert path_spec(links, "quad1", "quad0") == LinkSpec(0.15, 0.02, 0.10)   # every vehicle pair: the spec
    assert path_spec(links, "quad1", "ground") == LinkSpec(0.15, 0.02, 0.10)  # the ground's own spec is empty
    assert path_spec(links, "quad2", "quad1").loss == 0.30                    # quad2's bad link, both ways
    assert path_spec(links, "quad0", "quad2").loss == 0.30


def _plan(links, partitions=(), host="quad1", seed=3):
    addrs = {"169.254.1.1": "ground", "169.254.1.100": "quad0", "169.254.1.101": "quad1", "169.254.1.102": "quad2"}
    return ShaperPlan(host, "169.254.1.101", "tsqabcdef-q1", "tsqabcdef",
                      {h: vars(s) for h, s in links.items()}, addrs, [p.as_dict() for p in partitions], 0, seed)


def test_shaper_core_delay_jitter_and_loss_are_what_was_asked():
    core = ShaperCore(_plan(parse_links(["delay=150ms,jitter=20ms,loss=10%"], 3)))
    n, delays, lost = 100_000, [], 0
    for i in range(n):
        verdict, release = core.decide("169.254.1.100", i * 1000, 0)
        if verdict == "loss":
            lost += 1
        else:
            delays.append((release - i * 1000) / 1e6)
    # binomial: 10 % ± 4 sigma (sigma = sqrt(p(1-p)/n) = 0.095 %)
    assert abs(lost / n - 0.10) < 4 * math.sqrt(0.09 / n)
    d = np.asarray(delays)
    assert d.min() >= 130.0 - 1e-6 and d.max() <= 170.0 + 1e-6       # 150 ± 20 ms, uniform
    assert abs(d.mean() - 150.0) < 4 * 40.0 / math.sqrt(12 * d.size)  # mean of U(130, 170) within 4 sigma
    assert core.counts["loss"] == lost and core.counts["packets"] == n


def test_shaper_core_partition_window_is_relative_to_the_start():
    t0 = 1_000_000_000_000
    part = Partition("quad2", 5.0, 3.0)
    core = ShaperCore(_plan(parse_links(None, 3), [part]))                   # this host: quad1
    s = lambda t: t0 + int(t * 1e9)                                          # noqa: E731
    assert core.decide("169.254.1.102", 0, s(6.0))[0] == "pass"              # before start(): no partition
    core.start(t0)
    assert core.decide("169.254.1.102", 0, s(4.999))[0] == "pass"
    assert core.decide("169.254.1.102", 0, s(5.0))[0] == "partition"         # from the cut host: dropped
    assert core.decide("169.254.1.100", 0, s(6.0)) == ("pass", 0)            # others: untouched
    assert core.decide("169.254.1.102", 0, s(8.0))[0] == "pass"              # healed at 5 + 3 s
    own = ShaperCore(_plan(parse_links(None, 3), [Partition("quad1", 5.0, 3.0)]))
    own.start(t0)                                                           # this host cut off: all dropped
    assert {own.decide(a, 0, s(6.0))[0] for a in ("169.254.1.1", "169.254.1.100", "169.254.1.102")} == {"partition"}
    assert core.decide("10.9.9.9", 7, s(6.0)) == ("pass", 7)                # not a run host: never held
    core.cut_hosts.add("quad0")                     # a cut by command (the fault supervisor's hook)
    assert core.decide("169.254.1.100", 0, s(9.0))[0] == "partition"
    assert core.decide("169.254.1.1", 0, s(9.0)) == ("pass", 0)
    core.cut_hosts.discard("quad0")
    assert core.decide("169.254.1.100", 0, s(9.0)) == ("pass", 0)


def test_the_shaper_rule_queues_only_other_hosts_traffic_on_the_veth():
    rules = queue_rules(_plan(parse_links(None, 3)))
    rule = next(r for r in rules if "NFQUEUE" in r)
    assert rule[rule.index("-i") + 1] == "tsqabcdef-q1"
    assert rule[rule.index("!") + 1:rule.index("!") + 3] == ["-s", "169.254.1.101"]   # own traffic never queued
    assert "--queue-bypass" not in rule      # a dead shaper cuts the host off, never silently unimpaired


# --- the host layout --------------------------------------------------------------------------
def test_host_plan_names_fit_and_addresses_are_link_local():
    p = netns.plan("0a1b2c", netns.MAX_VEHICLES)
    names = [h.ifname for h in p.hosts] + [h.peer for h in p.hosts] + [p.bridge]
    assert max(len(n) for n in names) <= 15                             # IFNAMSIZ - 1
    assert len(set(names)) == len(names) and all(n.startswith("tsq0a1b2c-") for n in names)
    assert all(ns.startswith("tsq0a1b2c-") for ns in p.namespaces)
    addrs = [h.address for h in p.hosts]
    assert len(set(addrs)) == len(addrs)
    for a in addrs:
        o = [int(x) for x in a.split(".")]
        assert o[:2] == [169, 254] and o[2] not in (0, 255)            # RFC 3927: not the first/last /24
    assert p.host("quad3").address == "169.254.1.103" and p.ground.address == "169.254.1.1"
    with pytest.raises(ValueError):
        netns.plan("0a1b2c", netns.MAX_VEHICLES + 1)
    assert netns.host_of_namespace("/quad12") == "quad12" and netns.host_of_namespace("/") == "ground"


def test_cyclone_config_binds_the_host_interface_with_multicast_discovery():
    h = netns.plan("0a1b2c", 2).host("quad1")
    root = ET.fromstring(netns.cyclone_config(h))
    ns = {"c": "https://cdds.io/config"}
    assert root.find(".//c:NetworkInterface", ns).get("name") == h.ifname
    assert root.find(".//c:AllowMulticast", ns).text == "spdp"
    assert root.find(".//c:DontRoute", ns).text == "true"


# --- measurement ----------------------------------------------------------------------------
def test_state_record_round_trip_and_a_torn_last_row(tmp_path):
    rec = StateRecord(tmp_path / "r.bin", flush_every=3)
    for k in range(7):
        rec.write(k * 10_000_000, np.full(12, float(k)), k % 2 == 1)
    rec.close()
    rows = read_state_record(tmp_path / "r.bin")
    assert rows.size == 7 and rows["x"][6, 11] == 6.0 and list(rows["pose"][:3]) == [0, 1, 0]
    raw = (tmp_path / "r.bin").read_bytes()
    (tmp_path / "torn.bin").write_bytes(raw[:-ROW.itemsize // 2])   # a writer killed mid-row
    assert read_state_record(tmp_path / "torn.bin").size == 6


def _scenario(n=3):
    from tsquad_formation.scenario import load_scenario, with_overrides
    return with_overrides(load_scenario("x"), n)


def test_truth_result_puts_every_host_record_on_the_launcher_grid():
    sc = _scenario(2)
    t0 = 5_000_000_000
    recs = []
    for k in range(3):       # each host ticks on its own phase (3 ms, 7 ms ... off the launcher's grid)
        stamps = t0 - 1_000_000_000 + (3 + 2 * k) * 1_000_000 + np.arange(0, 700) * 10_000_000
        rows = np.zeros(stamps.size, ROW)
        rows["stamp_ns"] = stamps
        rows["x"][:, 6] = k + 0.5 * (stamps - t0) / 1e9        # x = k + 0.5 t: linear, so interpolation is exact
        recs.append(rows)
    r = net_metrics.truth_result(sc, "original", recs, [[], [], []], t0, 5.0, 10_000_000, 5.0)
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(5.0) and r.t.size == 501
    for k in range(3):
        np.testing.assert_allclose(r.pos[:, k, 0], k + 0.5 * r.t, atol=1e-9)
        np.testing.assert_allclose(r.vel[:, k, 0], 0.0)
    from tsquad_formation.scenario import leader_reference
    assert np.allclose(r.ref_pos[250, 0], leader_reference(sc, 2.5)[[6, 8, 10]])


def test_pose_ages_and_delivered_fraction():
    t0 = 10**12
    ms = 1_000_000
    recs = []
    for j in range(3):
        rows = np.zeros(100, ROW)
        rows["stamp_ns"] = t0 + np.arange(100) * 10 * ms
        rows["pose"] = np.arange(100) % 2          # a pose every other tick: 50 per second
        recs.append(rows)
    pose_stamps = recs[1]["stamp_ns"][recs[1]["pose"] == 1]
    # receiver 2 got every other one of quad1's poses, each 150 ms old; receiver 1 got all of quad2's, 100 ms
    logs = {2: np.column_stack([np.full(25, 1), pose_stamps[::2], pose_stamps[::2] + 150 * ms]),
            1: np.column_stack([np.full(50, 2), pose_stamps, pose_stamps + 100 * ms])}
    ages = net_metrics.pose_ages(logs, t0, 1.0)
    assert ages["samples"] == 75 and ages["p50"] == 100.0 and ages["max"] == 150.0
    frac = net_metrics.delivered_fraction(logs, recs, {1: [2], 2: [1]}, t0, 1.0)
    assert frac == pytest.approx((50 + 25) / 100)


def test_partition_metrics_rejoin_time_of_an_exponential_return():
    """Follower 1 drifts radially out to 0.3 m during the cut and returns as 0.3·exp(−t/τ) after the
    heal: it is back within 5 cm at τ·ln(0.3/0.05) (its spacing errors are 0.87× the radial one)."""
    sc = _scenario(3)
    t = np.arange(0, 20.0 + 1e-9, 0.01)
    start, length, tau, peak = 5.0, 3.0, 1.0, 0.3
    heal = start + length
    e = np.where(t < start, 0.0, np.where(t < heal, peak * (t - start) / length, peak * np.exp(-(t - heal) / tau)))
    R = sc.radius
    ang = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    pos = np.zeros((t.size, 4, 3))
    pos[:, 1:, 0] = R * np.cos(ang)
    pos[:, 1:, 1] = R * np.sin(ang)
    pos[:, 1, 0] += e                                      # follower 1 (host quad1) at angle 0: radial drift
    from tsquad_formation.fleet_sim import SimResult
    res = SimResult(sc, "original", t, pos, np.zeros_like(pos), np.zeros((t.size, 4)), pos.copy(), 1.0)
    (m,) = net_metrics.partition_metrics(res, [Partition("quad1", start, length)])
    assert m["host"] == "quad1" and m["start_s"] == start and m["duration_s"] == length
    assert m["rejoin_s"] == pytest.approx(tau * math.log(peak / 0.05), abs=0.011)
    assert m["max_radial_error_m"] == pytest.approx(peak, abs=1e-3)
    # the drift is outward: it only widens pairs, and the leader (at the centre) stays R from the others
    assert m["min_separation_m"] == pytest.approx(sc.radius, abs=1e-3)
    # a follower that never returns has no rejoin time
    pos[:, 1, 0] += np.where(t >= heal, 0.5, 0.0)
    (m,) = net_metrics.partition_metrics(res, [Partition("quad1", start, length)])
    assert m["rejoin_s"] is None


def test_start_time_asks_again_when_a_reply_is_lost(monkeypatch):
    """A service drops a reply to a client whose reply reader it has not matched yet (rmw_cyclonedds;
    the standalone runtime too): over a slow, lossy link the first set_parameters(start_time_s) can go
    unanswered, and the launcher must ask again instead of waiting out its whole timeout (the netns
    flake of 2026-12-15). The t0 it returns is that of the request answered."""
    from types import SimpleNamespace

    from tsquad_bringup.net import wallclock

    class Fut:
        def __init__(self, answer):
            self.answer = answer

        def done(self):
            return self.answer is not None

        def result(self):
            return self.answer

    sent = []

    class Client:
        def wait_for_service(self, timeout_sec):
            return True

        def call_async(self, req):
            sent.append(req.parameters[0].value.double_value)
            ok = SimpleNamespace(results=[SimpleNamespace(successful=True, reason="")])
            return Fut(None if len(sent) == 1 else ok)          # the first reply is lost

    waited = []
    f = SimpleNamespace(
        monitor=SimpleNamespace(create_client=lambda *a: Client()),
        executor=SimpleNamespace(spin_until_future_complete=lambda fut, timeout_sec: waited.append(timeout_sec)),
        say=lambda text: None,
    )
    t0, why = wallclock.set_start(f, timeout=30.0, attempt_s=0.05)
    assert why is None and len(sent) == 2 and t0 / 1e9 == pytest.approx(sent[-1], abs=1e-6)
    assert max(waited) <= 0.05
    # a leader that never answers: a clear reason once the timeout is spent, not a hang
    sent.clear()
    Client.call_async = lambda self, req: (sent.append(0), Fut(None))[1]
    t0, why = wallclock.set_start(f, timeout=0.2, attempt_s=0.05)
    assert t0 == 0 and "did not answer set_parameters(start_time_s) within 0.2 s" in why and len(sent) >= 2
