"""The fleet across network-namespace hosts (issue 9; needs root, iproute2, iptables, netfilterqueue —
scripts/netns_setup.sh): a three-host flight over a 100 ms, 10 % lossy network, and nothing left
behind — after a normal exit, a SIGTERM and a SIGKILL of the launcher (then ``--clean``) — with the
root namespace's addresses, routes, links and firewall rules unchanged throughout."""
from __future__ import annotations

import json
import os
import queue
import re
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tsquad_bringup.net import hosts, netns

WHY = hosts.netns_problem(shaping=True)
pytestmark = [pytest.mark.standalone_only,
              pytest.mark.skipif(WHY is not None, reason=f"netns hosts unavailable: {WHY}"),
              pytest.mark.long_flight]

LINK = "delay=100ms,loss=10%"
DELAY_MS, LOSS = 100.0, 0.10


def root_snapshot() -> dict:
    """The root namespace's network configuration (comment lines with dates dropped)."""
    cmds = {"addr": ["ip", "-j", "addr"], "route": ["ip", "-j", "route", "show", "table", "all"],
            "route6": ["ip", "-6", "-j", "route", "show", "table", "all"], "link": ["ip", "-j", "link"],
            "nft": ["nft", "list", "ruleset"], "iptables": ["iptables-save"],
            "iptables-legacy": ["iptables-legacy-save"]}
    out = {}
    for name, argv in cmds.items():
        if shutil.which(argv[0]):
            r = subprocess.run(argv, capture_output=True, text=True)
            out[name] = "\n".join(line for line in r.stdout.splitlines() if not line.startswith("#"))
    return out


def run_namespaces(run_id: str) -> list[str]:
    return sorted(n for n in os.listdir(netns.NETNS_DIR) if n.startswith(f"tsq{run_id}-")) \
        if netns.NETNS_DIR.is_dir() else []


def assert_nothing_left(run_id: str, out: Path, before: dict) -> None:
    assert run_namespaces(run_id) == []
    assert not (netns.STATE_DIR / f"{run_id}.json").exists()
    pids = json.loads((out / "logs" / "pids.json").read_text())
    alive = {n: p for n, p in pids.items() if netns._proc_start(p) is not None and not netns._zombie(p)}
    assert alive == {}
    leftovers = subprocess.run(["pgrep", "-f", f"tsq{run_id}"], capture_output=True, text=True).stdout.split()
    assert leftovers == [], leftovers                         # no shaper (its plan path names the run)
    assert root_snapshot() == before


class Launch:
    """``tsquad launch`` as a child; its stderr lines on a queue (to await 'flying')."""

    def __init__(self, out: Path, duration: float, *extra):
        self.out = out
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x", "--followers", "2",
             "--duration", str(duration), "--hosts", "netns", "--link", LINK, "--runtime", "standalone",
             "--out", str(out), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=dict(os.environ, TSQUAD_RUNTIME="standalone"))
        self.lines: queue.Queue = queue.Queue()
        self.text: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()
        self.run_id = None

    def _read(self):
        for line in self.proc.stderr:
            self.text.append(line)
            self.lines.put(line)
        self.lines.put(None)

    def wait_for(self, pattern: str, timeout: float = 180.0) -> re.Match:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            m = re.search(pattern, line)
            if m:
                return m
        raise AssertionError(f"no {pattern!r} from the launcher (rc {self.proc.poll()}):\n{''.join(self.text)[-3000:]}")

    def started(self) -> str:
        self.run_id = self.wait_for(r"namespaces tsq([0-9a-f]{6})-\*").group(1)
        self.wait_for(r"^flying \[")
        return self.run_id


def wait_exit(pids: list[int], timeout: float) -> list[int]:
    """Wait (pidfd: the exit is an event) until every pid is gone; the ones still alive."""
    fds = {}
    for p in pids:
        try:
            fds[os.pidfd_open(p)] = p
        except ProcessLookupError:
            pass
    end = time.monotonic() + timeout
    while fds and time.monotonic() < end:
        ready, _, _ = select.select(list(fds), [], [], max(0.0, end - time.monotonic()))
        for fd in ready:
            os.close(fd)
            fds.pop(fd)
    alive = [p for p in fds.values() if not netns._zombie(p)]
    for fd in fds:
        os.close(fd)
    return alive


CUT_S, CUT_LEN, DURATION = 13.0, 3.0, 22.0


@pytest.mark.timeout(300)
def test_three_hosts_fly_the_formation_over_a_delayed_lossy_network_and_through_a_partition(tmp_path):
    before = root_snapshot()
    out = tmp_path / "net"
    run = Launch(out, DURATION, "--partition", f"quad1@{CUT_S:g}s+{CUT_LEN:g}s")
    run.started()
    assert root_snapshot() == before                      # nothing in the root namespace, even in flight
    for ns in run_namespaces(run.run_id):                 # and no host has a route off the run's link
        routes = json.loads(subprocess.run(["ip", "-n", ns, "-j", "route"], capture_output=True, text=True).stdout)
        assert all(r["dst"] == "169.254.0.0/16" for r in routes), (ns, routes)
    rc = run.proc.wait(timeout=240)
    stdout = run.proc.stdout.read()
    assert rc == 0, "".join(run.text)[-3000:]
    assert '"pose_age_ms"' in stdout and '"partitions"' in stdout       # the network figures printed
    m = json.loads((out / "metrics.json").read_text())
    floor = 0.5 * min(m["radius_m"], m["spacing_m"])
    # the formation before the cut (5 s .. 13 s), from the hosts' own records: the followers track
    # r_0(t − 100 ms) + o_i; the x leader's top speed is 1.875 m / 3 s = 0.625 m/s, so the lag alone
    # is ≤ 6.25 cm, on top of this 2-follower case's own convergence (the offline lock-step twin's
    # radial RMS over t ≥ 5 s, a perfect network)
    import numpy as np

    from tsquad_formation.formation_metrics import formation_errors
    d = np.genfromtxt(out / "trajectories.csv", delimiter=",", names=True)
    t = np.unique(d["t_s"])
    pos = np.stack([np.column_stack([d[a][d["vehicle"] == v] for a in ("x_m", "y_m", "z_m")]) for v in range(3)], 1)
    radial, _ = formation_errors(pos, m["radius_m"], m["spacing_m"])
    before_cut = (t >= 5.0) & (t < CUT_S)
    assert np.sqrt(np.mean(radial[before_cut] ** 2)) < m["offline_graph_sim"]["radial_error_rms_m"] + 0.0625
    assert m["min_separation_m"] >= floor                 # the whole flight, the partition included
    # the partition: quad1 hears nothing for 3 s, holds hover (its controller's hold once the formation
    # node's inputs are 0.6 s stale and its reference 0.3 s old), then rejoins within 5 s of the heal
    (p,) = m["partitions"]
    assert (p["host"], p["start_s"], p["duration_s"]) == ("quad1", CUT_S, CUT_LEN)
    assert p["min_separation_m"] >= floor
    assert p["rejoin_s"] is not None and p["rejoin_s"] <= 5.0, p
    hold = (t >= CUT_S + 1.5) & (t < CUT_S + CUT_LEN)
    speed = np.linalg.norm(np.column_stack([d[a][d["vehicle"] == 1] for a in ("vx_m_s", "vy_m_s", "vz_m_s")]), axis=1)
    assert speed[hold].max() < 0.2, speed[hold].max()     # a hover: the leader meanwhile moves at up to 0.6 m/s
    lines = [ln for f in (out / "logs").glob("*.log") for ln in f.read_text().splitlines()
             if "[quad1.controller]" in ln]
    assert any("holding hover" in ln for ln in lines) and any("reference is back" in ln for ln in lines)
    net = m["network"]
    assert set(net["hosts"]) == {"ground", "quad0", "quad1", "quad2"}
    assert "/launcher" in net["hosts"]["ground"]["nodes"] and "/markers" in net["hosts"]["ground"]["nodes"]
    assert set(net["hosts"]["quad1"]["nodes"]) == {"/quad1/dynamics", "/quad1/controller", "/quad1/formation"}
    assert net["link"]["quad1"] == {"delay_ms": DELAY_MS, "jitter_ms": 0.0, "loss": LOSS}
    # every neighbour pose crossed one link: held at least the asked delay
    assert DELAY_MS <= net["pose_age_ms"]["p50"] < DELAY_MS + 50.0
    # best effort: a lost pose is not resent, and both neighbour pairs involve quad1, cut for 3 of 22 s;
    # ~1900 poses: sigma(loss) ≈ 0.7 %. Never more than the network passed; less when a starved
    # formation node lets its 5-deep reader overwrite poses (a loaded machine: up to ~10 % more)
    expect = (1 - LOSS) * (1 - CUT_LEN / DURATION)
    assert expect - 0.10 <= net["delivered_fraction"] <= expect + 0.03
    sh = net["shaper"]
    assert set(sh) == {"ground", "quad0", "quad1", "quad2"}
    for h, s in sh.items():
        n = s["packets"] - s["partition"]
        assert n > 1000, (h, s)
        if h != "quad0":            # the leader subscribes to nothing of quad1's: nothing to drop there
            assert s["partition"] > 0, (h, s)
        assert abs(s["loss"] / n - LOSS) < 5 * (LOSS * (1 - LOSS) / n) ** 0.5, (h, s)   # binomial, 5 sigma
    assert not any("Traceback" in f.read_text() for f in (out / "logs").glob("*.log"))   # zero node crashes
    assert_nothing_left(run.run_id, out, before)


@pytest.mark.timeout(300)
def test_sigterm_and_sigkill_of_two_concurrent_runs_leave_nothing(tmp_path):
    """Two runs at once (each its own names; neither touches the other's): one launcher gets SIGTERM
    and removes its hosts itself; the other is SIGKILLed — its nodes and shapers die with it (parent-
    death signal, the closed pipe), its namespaces and record stay until ``--clean`` removes them."""
    before = root_snapshot()
    term, kill = Launch(tmp_path / "term", 60.0), Launch(tmp_path / "kill", 60.0)
    t_id, k_id = term.started(), kill.started()
    assert t_id != k_id and run_namespaces(t_id) and run_namespaces(k_id)
    pids = list(json.loads((tmp_path / "kill" / "logs" / "pids.json").read_text()).values())
    kill.proc.kill()
    kill.proc.wait(timeout=30)
    term.proc.send_signal(signal.SIGTERM)
    assert term.proc.wait(timeout=60) == 130
    assert run_namespaces(t_id) == [] and not (netns.STATE_DIR / f"{t_id}.json").exists()
    # the dead run left its namespaces and its record, naming the dead launcher
    assert run_namespaces(k_id)
    rec = json.loads((netns.STATE_DIR / f"{k_id}.json").read_text())
    assert rec["pid"] == kill.proc.pid and set(rec["namespaces"]) == set(run_namespaces(k_id))
    assert wait_exit(pids, 30.0) == []
    r = subprocess.run([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--clean"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and f"removed run {k_id}" in r.stdout, r.stdout + r.stderr
    assert_nothing_left(t_id, tmp_path / "term", before)
    assert_nothing_left(k_id, tmp_path / "kill", before)
    r = subprocess.run([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--clean"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and f"run {k_id}" not in r.stdout
