"""The userspace link shaper of ``--hosts netns`` (this kernel has no netem qdisc).

One shaper process per host namespace. An iptables rule (NFQUEUE target) in that namespace sends every IPv4
packet arriving on the host's veth from another host (``ip saddr != own``: the host's own
traffic, e.g. dynamics -> controller, never enters the queue) to NFQUEUE; the shaper gets each
packet's IP header (``netfilterqueue``), and

* drops it while its sender or this host is partitioned (``--partition``),
* drops it with the path's loss probability,
* else holds it for the path's delay + uniform jitter and then accepts it.

"The path" is ``links.path_spec(sender, this host)``: every packet between two hosts is impaired
exactly once, at its receiver. ``ShaperCore`` is the decision (pure, seeded, testable without
root); ``main`` is the process: it installs its rule after binding the queue, prints ``ready``,
reads ``start <t0 wall ns>`` (the flight's time origin, for the partitions) and ``cut HOST`` /
``heal HOST`` (a partition now, for the fault supervisor's hook) on stdin, and on
SIGINT/SIGTERM or stdin EOF releases what it holds, removes its rule and prints one JSON line of
statistics (packets, drops, the delay it added versus the delay asked).

Run: ``python -m tsquad_bringup.net.shaper PLAN.json`` inside the namespace (the launcher does it).
"""
from __future__ import annotations

import heapq
import json
import os
import random
import select
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .links import LinkSpec, Partition, path_spec


@dataclass
class ShaperPlan:
    """Everything one host's shaper needs (JSON in the host's directory, written by the launcher)."""
    host: str
    address: str
    ifname: str
    table: str                          # iptables chain name (per run)
    links: dict                         # {host: LinkSpec fields} of every vehicle host
    addresses: dict                     # {address: host} of every host of the run
    partitions: list = field(default_factory=list)    # [Partition fields]
    queue: int = 0
    seed: int = 0

    def to_json(self) -> str:
        return json.dumps(self.__dict__, indent=1)

    @classmethod
    def from_json(cls, text: str) -> "ShaperPlan":
        return cls(**json.loads(text))


class ShaperCore:
    """The per-packet decision of one host's shaper (no I/O).

    ``decide(src_address, now_mono_ns, wall_ns)`` -> ``("pass", release_mono_ns)``, ``("loss",
    None)`` or ``("partition", None)``. Partition windows are relative to the flight's time
    origin ``t0_ns`` (wall clock, set by ``start``); before it no partition applies."""

    def __init__(self, plan: ShaperPlan):
        self.plan = plan
        self.links = {h: LinkSpec(**v) for h, v in plan.links.items()}
        self.hosts = dict(plan.addresses)
        self.rng = random.Random(plan.seed)
        self.partitions = [Partition(**p) for p in plan.partitions]
        self.t0_ns: int | None = None
        #: hosts cut off now by command (``cut``/``heal``: the fault supervisor's partitions)
        self.cut_hosts: set[str] = set()
        self._path: dict[str, LinkSpec] = {}
        self.counts = {"packets": 0, "passed": 0, "loss": 0, "partition": 0, "unknown_source": 0}

    def start(self, t0_ns: int) -> None:
        self.t0_ns = int(t0_ns)

    def spec_from(self, sender: str) -> LinkSpec:
        s = self._path.get(sender)
        if s is None:
            s = self._path[sender] = path_spec(self.links, sender, self.plan.host)
        return s

    def partitioned(self, host: str, wall_ns: int) -> bool:
        if self.t0_ns is None:
            return False
        t = (wall_ns - self.t0_ns) / 1e9
        return any(p.host == host and p.start_s <= t < p.end_s for p in self.partitions)

    def decide(self, src: str, now_ns: int, wall_ns: int) -> tuple[str, int | None]:
        self.counts["packets"] += 1
        sender = self.hosts.get(src)
        if sender is None:                  # not one of the run's hosts: never delayed, counted
            self.counts["unknown_source"] += 1
            self.counts["passed"] += 1
            return "pass", now_ns
        if self.cut_hosts and (sender in self.cut_hosts or self.plan.host in self.cut_hosts):
            self.counts["partition"] += 1
            return "partition", None
        if self.partitions and (self.partitioned(sender, wall_ns) or self.partitioned(self.plan.host, wall_ns)):
            self.counts["partition"] += 1
            return "partition", None
        spec = self.spec_from(sender)
        if spec.loss > 0 and self.rng.random() < spec.loss:
            self.counts["loss"] += 1
            return "loss", None
        d = spec.delay_s
        if spec.jitter_s > 0:
            d += self.rng.uniform(-spec.jitter_s, spec.jitter_s)
        self.counts["passed"] += 1
        return "pass", now_ns + int(round(d * 1e9))


class DelayStats:
    """Added delay minus asked delay per released packet (ns), kept in a bounded reservoir."""

    def __init__(self, cap: int = 200_000, seed: int = 1):
        self.cap = cap
        self.n = 0
        self.err: list[int] = []
        self.rng = random.Random(seed)

    def add(self, err_ns: int) -> None:
        self.n += 1
        if len(self.err) < self.cap:
            self.err.append(err_ns)
        else:
            j = self.rng.randrange(self.n)
            if j < self.cap:
                self.err[j] = err_ns

    def summary(self) -> dict:
        if not self.err:
            return {"released": self.n}
        e = np.abs(np.asarray(self.err, dtype=float)) / 1e6
        return {"released": self.n, "delay_error_ms": {"p50": round(float(np.percentile(e, 50)), 4),
                                                       "p99": round(float(np.percentile(e, 99)), 4),
                                                       "max": round(float(e.max()), 4)}}


def iptables() -> str:
    """The iptables binary: the nf_tables backend if installed (the kernel has no nftables
    ``queue`` expression, but iptables-nft's NFQUEUE target goes through its xtables compat)."""
    import shutil
    return shutil.which("iptables-nft") or shutil.which("iptables") or "iptables"


def queue_rules(plan: ShaperPlan) -> list[list[str]]:
    """The host's rules: its own chain ``plan.table`` (per-run name) from INPUT, sending IPv4 from
    other hosts on its veth to this shaper's queue (no bypass: if the shaper is gone the host is
    cut off, never silently unimpaired)."""
    c = plan.table
    return [["-N", c], ["-A", c, "-i", plan.ifname, "!", "-s", plan.address, "-j", "NFQUEUE",
                        "--queue-num", str(plan.queue)], ["-I", "INPUT", "1", "-j", c]]


def remove_rules(plan: ShaperPlan) -> list[list[str]]:
    return [["-D", "INPUT", "-j", plan.table], ["-F", plan.table], ["-X", plan.table]]


def _iptables(rules: list[list[str]], check: bool = True) -> None:
    for r in rules:
        out = subprocess.run([iptables(), "-w", *r], capture_output=True, text=True)
        if check and out.returncode != 0:
            raise RuntimeError(f"iptables {' '.join(r)}: {out.stderr.strip()}")


class Shaper:
    """The process: NFQUEUE in, the core's verdicts out, on one thread (select loop)."""

    def __init__(self, plan: ShaperPlan):
        from netfilterqueue import COPY_PACKET, NetfilterQueue
        self.plan = plan
        self.core = ShaperCore(plan)
        self.stats = DelayStats(seed=plan.seed + 1)
        self.held: list = []                # heap of (release ns, seq, asked ns, arrival ns, packet)
        self.seq = 0
        self.max_held = 0
        self.nfq = NetfilterQueue()
        self.nfq.bind(plan.queue, self._on_packet, max_len=16384, mode=COPY_PACKET, range=20,
                      sock_len=8 << 20)
        self.fd = self.nfq.get_fd()

    def _on_packet(self, pkt) -> None:
        now = time.monotonic_ns()
        hdr = pkt.get_payload()
        src = socket.inet_ntoa(hdr[12:16]) if len(hdr) >= 16 else ""
        verdict, release = self.core.decide(src, now, time.time_ns())
        if verdict != "pass":
            pkt.drop()
        elif release <= now:
            pkt.accept()
        else:
            self.seq += 1
            heapq.heappush(self.held, (release, self.seq, release - now, now, pkt))
            if len(self.held) > self.max_held:
                self.max_held = len(self.held)

    def _release_due(self) -> None:
        now = time.monotonic_ns()
        while self.held and self.held[0][0] <= now:
            release, _, asked, arrival, pkt = heapq.heappop(self.held)
            pkt.accept()
            self.stats.add(time.monotonic_ns() - arrival - asked)

    def run(self, control, stop) -> None:
        """Until ``stop()``: release due packets, take new ones, read control lines."""
        inputs = [self.fd] + ([control] if control is not None else [])
        buf = b""
        while not stop():
            self._release_due()
            timeout = 0.2
            if self.held:
                timeout = max(0.0, (self.held[0][0] - time.monotonic_ns()) / 1e9)
            try:
                ready, _, _ = select.select(inputs, [], [], timeout)
            except InterruptedError:
                continue
            if self.fd in ready:
                self.nfq.run(block=False)
            if control is not None and control in ready:
                chunk = os.read(control, 4096)
                if not chunk:                # the launcher is gone
                    return
                buf += chunk
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    parts = line.decode().split()
                    if len(parts) == 2 and parts[0] == "start":
                        self.core.start(int(parts[1]))
                    elif len(parts) == 2 and parts[0] == "cut":
                        self.core.cut_hosts.add(parts[1])
                    elif len(parts) == 2 and parts[0] == "heal":
                        self.core.cut_hosts.discard(parts[1])

    def close(self) -> dict:
        for _, _, _, _, pkt in self.held:       # release what is held: nothing is lost at exit
            pkt.accept()
        self.held.clear()
        self.nfq.unbind()
        return {"host": self.plan.host, **self.core.counts, **self.stats.summary(), "max_held": self.max_held}


def _raise_priority() -> None:
    """The shaper stands in for the network, which does not compete with the hosts for the CPU:
    real-time round-robin (it sleeps in select between packets, and the kernel's RT throttling caps
    it anyway), else nice -10, so its release times do not wait behind the nodes on a loaded machine."""
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))
    except (OSError, AttributeError):
        try:
            os.setpriority(os.PRIO_PROCESS, 0, -10)
        except OSError:
            pass


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) != 1:
        print("usage: python -m tsquad_bringup.net.shaper PLAN.json", file=sys.stderr)
        return 2
    if os.environ.get("TSQUAD_PDEATHSIG", "") == "1":
        from tsquad_msgs_py.nodekit import set_parent_death_signal
        set_parent_death_signal()
    with open(argv[0]) as f:
        plan = ShaperPlan.from_json(f.read())
    stopping = {"flag": False}

    def on_signal(signum, frame):
        stopping["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    _raise_priority()
    shaper = Shaper(plan)
    _iptables(queue_rules(plan))
    print("ready", flush=True)
    try:
        shaper.run(sys.stdin.fileno(), lambda: stopping["flag"])
    finally:
        _iptables(remove_rules(plan), check=False)
        print(json.dumps(shaper.close()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
