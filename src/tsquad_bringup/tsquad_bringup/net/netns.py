"""Network hosts of ``tsquad launch --hosts netns``: namespaces, links, addresses, state records.

Layout of one run (run id ``rid``, six hex digits; docs/network.md):

* a network namespace per host — ``tsq<rid>-quadK`` for each vehicle, ``tsq<rid>-ground`` for
  the shared nodes and the launcher's monitor — and ``tsq<rid>-bridge`` holding the bridge
  ``tsq<rid>-br``;
* one veth pair per host, created directly into the two namespaces (``ip link add NAME netns
  HOST type veth peer name NAMEb netns BRIDGE``): ``tsq<rid>-qK`` / ``tsq<rid>-g`` in the host,
  ``…b`` enslaved to the bridge; no IPv6 address generation (IPv4 only);
* one IPv4 link-local address per host (ground 169.254.1.1, quadK 169.254.1.(100+K), /16):
  the only route of a host is that /16 on its veth, so nothing can leave the run's namespaces;
* nothing at all in the root namespace. The only trace outside the namespaces is the state
  record ``/run/tsquad/netns/<rid>.json`` (the launcher's pid and process start time), written
  before anything is created: a later run or ``tsquad launch --clean`` removes every run whose
  launcher is dead (checked by pid and start time) — its processes (found by namespace), its
  namespaces (with them their links and nftables rules) and the record.

``HostPlan``/``plan`` and ``cyclone_config`` are pure; the rest runs ``ip`` (iproute2) as root.
"""
from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from .links import GROUND

NETNS_DIR = Path("/run/netns")
STATE_DIR = Path("/run/tsquad/netns")
PREFIX = "tsq"
_RUN_RE = re.compile(rf"^{PREFIX}([0-9a-f]{{6}})-")
MAX_VEHICLES = 99                       # interface names stay within IFNAMSIZ (15 characters)
CLONE_NEWNET = 0x40000000


class NetError(RuntimeError):
    """A namespace operation failed (the message has the command and its error)."""


@dataclass(frozen=True)
class Host:
    name: str            # quadK or ground
    ns: str              # tsq<rid>-<name>
    ifname: str          # the host's end of its veth
    peer: str            # the bridge's end
    address: str         # IPv4 link-local

    @property
    def vehicle(self) -> int | None:
        return int(self.name[4:]) if self.name.startswith("quad") else None


@dataclass(frozen=True)
class HostPlan:
    run_id: str
    hosts: tuple
    bridge_ns: str
    bridge: str
    prefix_len: int = 16

    def host(self, name: str) -> Host:
        for h in self.hosts:
            if h.name == name:
                return h
        raise KeyError(name)

    @property
    def namespaces(self) -> list[str]:
        return [h.ns for h in self.hosts] + [self.bridge_ns]

    @property
    def ground(self) -> Host:
        return self.host(GROUND)


def new_run_id() -> str:
    return secrets.token_hex(3)


def plan(run_id: str, n_vehicles: int) -> HostPlan:
    """Names and addresses of a run with ``n_vehicles`` vehicle hosts and the ground."""
    if not re.fullmatch(r"[0-9a-f]{6}", run_id):
        raise ValueError(f"run id must be six hex digits, got {run_id!r}")
    if not 1 <= n_vehicles <= MAX_VEHICLES:
        raise ValueError(f"--hosts netns supports 1..{MAX_VEHICLES} vehicles, got {n_vehicles}")
    base = f"{PREFIX}{run_id}"
    hosts = [Host(GROUND, f"{base}-{GROUND}", f"{base}-g", f"{base}-gb", "169.254.1.1")]
    for k in range(n_vehicles):
        hosts.append(Host(f"quad{k}", f"{base}-quad{k}", f"{base}-q{k}", f"{base}-q{k}b", f"169.254.1.{100 + k}"))
    return HostPlan(run_id, tuple(hosts), f"{base}-bridge", f"{base}-br")


def host_of_namespace(ros_namespace: str) -> str:
    """The host a node of ROS namespace ``/quadK`` runs on (``/`` and anything else: ground)."""
    m = re.fullmatch(r"/quad(\d+)/?", ros_namespace)
    return f"quad{int(m.group(1))}" if m else GROUND


def cyclone_config(host: Host) -> str:
    """Cyclone DDS configuration of one host: its own veth only, multicast discovery (SPDP), data
    unicast to the readers that asked for it (as ROS 2 over WiFi is usually set up: multicast data
    on a radio goes at the lowest rate), SO_DONTROUTE, the default 10 s lease (a partition shorter
    than that heals without re-discovery), and participant announcements every 1 s instead of 30 s:
    on a lossy link a lost first announcement otherwise leaves two hosts strangers for up to 30 s
    (measured: a formation node first heard the leader 14 s after start at 10 % loss)."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- tsquad launch, hosts netns: host {host.name} ({host.address} on {host.ifname}, namespace {host.ns}) -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="{host.ifname}" multicast="true" />
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <SPDPInterval>1s</SPDPInterval>
    </Discovery>
  </Domain>
</CycloneDDS>
"""


# --- the imperative shell ---------------------------------------------------------------------
def missing_tools(shaping: bool) -> list[str]:
    """What ``--hosts netns`` needs and this machine lacks (empty: all there)."""
    out = []
    if shutil.which("ip") is None:
        out.append("ip (Debian package iproute2)")
    if shaping:
        if shutil.which("iptables-nft") is None and shutil.which("iptables") is None:
            out.append("iptables (Debian package iptables)")
        try:
            import netfilterqueue  # noqa: F401
        except ImportError:
            out.append("the Python package netfilterqueue (requirements-netns.txt; builds against Debian's "
                       "libnetfilter-queue-dev)")
    return out


def _run(argv: list[str], check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(argv, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if check and r.returncode != 0:
        raise NetError(f"{' '.join(argv)}: {r.stderr.strip() or r.stdout.strip() or f'exit {r.returncode}'}")
    return r


def _proc_start(pid: int) -> int | None:
    """Start time of a process (clock ticks since boot), None if it does not exist."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _record_path(run_id: str) -> Path:
    return STATE_DIR / f"{run_id}.json"


def write_record(p: HostPlan, out_dir: str = "") -> Path:
    """The state record of a run: written before anything is created (so a SIGKILL at any later
    point leaves something to find), naming the launcher by pid and process start time."""
    STATE_DIR.mkdir(parents=True, exist_ok=True)
    path = _record_path(p.run_id)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"run_id": p.run_id, "pid": os.getpid(), "start": _proc_start(os.getpid()),
                               "namespaces": p.namespaces, "out": str(out_dir),
                               "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, indent=1))
    tmp.replace(path)
    return path


def create(p: HostPlan) -> None:
    """The namespaces, the bridge, a veth pair per host and the addresses (nothing in the root ns)."""
    for ns in p.namespaces:
        _run(["ip", "netns", "add", ns])
    b = p.bridge_ns
    _run(["ip", "-n", b, "link", "add", p.bridge, "type", "bridge", "mcast_snooping", "0"])
    _run(["ip", "-n", b, "link", "set", p.bridge, "addrgenmode", "none"])
    for h in p.hosts:
        _run(["ip", "link", "add", h.ifname, "netns", h.ns, "type", "veth", "peer", "name", h.peer, "netns", b])
        _run(["ip", "-n", b, "link", "set", h.peer, "addrgenmode", "none"])
        _run(["ip", "-n", b, "link", "set", h.peer, "master", p.bridge, "up"])
        _run(["ip", "-n", h.ns, "link", "set", h.ifname, "addrgenmode", "none"])
        _run(["ip", "-n", h.ns, "addr", "add", f"{h.address}/{p.prefix_len}", "dev", h.ifname])
        _run(["ip", "-n", h.ns, "link", "set", h.ifname, "up"])
        _run(["ip", "-n", h.ns, "link", "set", "lo", "up"])
    _run(["ip", "-n", b, "link", "set", p.bridge, "up"])


def exec_argv(ns: str, argv: list[str]) -> list[str]:
    """``argv`` run inside namespace ``ns`` (``ip netns exec`` execs: the pid is the program's)."""
    return ["ip", "netns", "exec", ns, *argv]


def namespace_pids(ns: str) -> list[int]:
    r = _run(["ip", "netns", "pids", ns], check=False)
    return [int(x) for x in r.stdout.split() if x.isdigit()]


def destroy(run_id: str, namespaces: list[str] | None = None, grace_s: float = 3.0) -> list[str]:
    """Remove a run: kill every process still inside its namespaces (SIGTERM, then SIGKILL),
    delete the namespaces (their links and nftables rules go with them) and the state record.
    Returns the namespaces removed."""
    names = set(namespaces or [])
    if NETNS_DIR.is_dir():
        names |= {n for n in os.listdir(NETNS_DIR) if n.startswith(f"{PREFIX}{run_id}-")}
    names = {n for n in names if (NETNS_DIR / n).exists()}
    me = os.getpid()
    pids = {pid for ns in names for pid in namespace_pids(ns) if pid != me}
    for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 2.0)):
        alive = [pid for pid in pids if _proc_start(pid) is not None]
        for pid in alive:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + wait
        while alive and time.monotonic() < end:
            for pid in list(alive):
                try:
                    done, _ = os.waitpid(pid, os.WNOHANG)    # our own child: reap it
                except ChildProcessError:
                    done = pid if _proc_start(pid) is None or _zombie(pid) else 0
                if done:
                    alive.remove(pid)
            if alive:
                time.sleep(0.02)
        pids = set(alive)
        if not pids:
            break
    errors = []
    for ns in sorted(names):
        r = _run(["ip", "netns", "del", ns], check=False)
        if r.returncode != 0:
            errors.append(f"{ns}: {r.stderr.strip()}")
    rec = _record_path(run_id)
    if not errors:
        rec.unlink(missing_ok=True)
    else:
        raise NetError("could not delete " + "; ".join(errors))
    return sorted(names)


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


@dataclass
class StaleRun:
    run_id: str
    pid: int | None
    alive: bool
    namespaces: list = field(default_factory=list)


def runs() -> list[StaleRun]:
    """Every run with a state record or a namespace on this machine, and whether its launcher lives."""
    found: dict[str, StaleRun] = {}
    if STATE_DIR.is_dir():
        for f in STATE_DIR.glob("*.json"):
            try:
                rec = json.loads(f.read_text())
                pid, start = int(rec["pid"]), rec.get("start")
            except (OSError, ValueError, KeyError, TypeError):
                found[f.stem] = StaleRun(f.stem, None, False)
                continue
            alive = _proc_start(pid) is not None and (start is None or _proc_start(pid) == start)
            found[f.stem] = StaleRun(f.stem, pid, alive, list(rec.get("namespaces", [])))
    if NETNS_DIR.is_dir():
        for n in os.listdir(NETNS_DIR):
            m = _RUN_RE.match(n)
            if m:
                run = found.setdefault(m.group(1), StaleRun(m.group(1), None, False))
                if n not in run.namespaces:
                    run.namespaces.append(n)
    return sorted(found.values(), key=lambda r: r.run_id)


def clean_stale() -> list[tuple[str, list[str]]]:
    """Remove every run whose launcher is dead (or that has no record); live runs are left alone.
    Returns [(run id, namespaces removed)]."""
    out = []
    for r in runs():
        if r.alive and r.pid != os.getpid():
            continue
        out.append((r.run_id, destroy(r.run_id, r.namespaces)))
    return out


# --- the launcher's own network namespace -----------------------------------------------------
def _setns(fd: int) -> None:
    if hasattr(os, "setns"):                        # Python >= 3.12
        os.setns(fd, os.CLONE_NEWNET)
        return
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.setns(fd, CLONE_NEWNET) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"setns: {os.strerror(err)}")


class NamespaceEntry:
    """Move the calling thread (the launcher's main thread, before its DDS participant exists)
    into a run's namespace, and back. Threads started afterwards (Cyclone's) inherit it."""

    def __init__(self, ns: str):
        self.ns = ns
        self._home = None

    def enter(self) -> None:
        self._home = os.open("/proc/thread-self/ns/net", os.O_RDONLY)
        fd = os.open(NETNS_DIR / self.ns, os.O_RDONLY)
        try:
            _setns(fd)
        finally:
            os.close(fd)

    def leave(self) -> None:
        if self._home is not None:
            try:
                _setns(self._home)
            finally:
                os.close(self._home)
                self._home = None
