"""The wall-clock flight stage of ``tsquad launch --clock wall`` (and ``--hosts netns``).

No clock node: every node runs on its own wall clock. Once the graph is up and every follower's
formation node is publishing (``wait_formed``: it has heard the leader over the link), the launcher picks
the flight's time origin t0 (wall-clock ns, ``START_LEAD_S`` ahead) and sets it on the leader
(``/quad0/leader`` parameter ``start_time_s``, a set_parameters call — over the impaired
network when the leader is on another host); until then the leader publishes its t = 0
reference, so the fleet hovers at its start. The shapers learn t0 too (partition times are
relative to it). The launcher then watches the nodes for ``duration`` s of wall time after t0
and stops them; the flight is measured from the hosts' own records (``net.metrics``).
"""
from __future__ import annotations

import sys
import time

from ..graph.flight import EXIT_NODE_FAILED, EXIT_OK
from ..graph.processes import cpu_seconds
from ..graph.progress import Progress

#: how far ahead of "now" the start time is set (a set_parameters round trip over the link)
START_LEAD_S = 1.0
#: recorded past the end of the flight, so every record covers t = duration
TAIL_S = 0.2
LEADER = "/quad0/leader"
#: wall seconds to wait for the start time's answer before asking again (several round trips of a slow link)
ATTEMPT_S = 3.0


def set_start(f, timeout: float = 30.0, tries: int = 3, attempt_s: float = ATTEMPT_S) -> tuple[int, str | None]:
    """Set the leader's start time: (t0 ns, None), or (0, why not). t0 is picked once the service is
    matched; if the answer comes back after t0, a later t0 (twice the lead) is set again — until then
    the leader holds its t = 0 reference, so re-setting it moves nothing.

    A request without an answer within ``attempt_s`` is sent again (a new t0), until ``timeout``:
    a service answers only a client whose reply reader it has matched (rmw_cyclonedds; the
    standalone runtime does the same), and over a delayed, lossy link that match can come after the
    first request, whose reply is then dropped. The leader takes the requests in order, so the t0
    of the request answered is the one it holds."""
    from tsquad_msgs_py import msg as M
    from tsquad_msgs_py import srv
    cli = f.monitor.create_client(srv.SetParameters, f"{LEADER}/set_parameters")
    if not cli.wait_for_service(timeout_sec=timeout):
        return 0, f"{LEADER} offered no set_parameters service within {timeout:g} s"
    lead = START_LEAD_S
    deadline = time.monotonic() + timeout
    late_tries = 0
    while time.monotonic() < deadline:
        t0 = time.time_ns() + int(lead * 1e9)
        req = srv.SetParameters.Request()
        req.parameters = [M.Parameter(name="start_time_s", value=M.ParameterValue(type=3, double_value=t0 / 1e9))]
        fut = cli.call_async(req)
        f.executor.spin_until_future_complete(fut, timeout_sec=min(attempt_s, max(0.0, deadline - time.monotonic())))
        if not fut.done() or fut.result() is None:
            f.say(f"tsquad launch: note: no answer to start_time_s within {attempt_s:g} s; asking again")
            continue
        res = fut.result().results[0]
        if not res.successful:
            return 0, f"{LEADER} refused start_time_s: {res.reason}"
        late = time.time_ns() - t0
        if late <= 0:
            return t0, None
        late_tries += 1
        if late_tries >= tries:
            return t0, None
        f.say(f"tsquad launch: note: the start time's answer came {late / 1e6:.0f} ms after t0; setting a later one")
        lead *= 2
    return 0, f"{LEADER} did not answer set_parameters(start_time_s) within {timeout:g} s"


def wait_formed(f, timeout: float = 60.0) -> str | None:
    """Wait until every follower's formation node has published a reference (it has heard the leader
    and its own pose: across hosts, matched and delivered over the link), so the flight starts with
    the whole fleet flying its law; None, or which followers did not."""
    n = f.sc.n_vehicles
    end = time.monotonic() + timeout
    missing = [k for k in range(1, n) if not f.monitor.refs[k]]
    while missing and time.monotonic() < end:
        f.executor.spin_once(timeout_sec=0.05)
        f.monitor.drain()
        if [c for c in f.children if c.poll() is not None] or f.net.dead_helpers():
            return "a node or helper died before the start"
        missing = [k for k in range(1, n) if not f.monitor.refs[k]]
    if missing:
        return (f"the formation node of {', '.join(f'/quad{k}' for k in missing)} published no reference within "
                f"{timeout:g} s (it never heard the leader or its own pose)")
    return None


def fly(f) -> int:
    """Set t0, fly ``f.duration`` s of wall time; EXIT_NODE_FAILED if a node or helper dies."""
    why = wait_formed(f)
    if why:
        print(f"tsquad launch: {why}", file=sys.stderr)
        return EXIT_NODE_FAILED
    t0, why = set_start(f)
    if why:
        print(f"tsquad launch: {why}", file=sys.stderr)
        return EXIT_NODE_FAILED
    f.net.begin(t0)
    end = t0 + int((f.duration + TAIL_S) * 1e9)
    prog = Progress(f.duration, sys.stderr)
    cpu0, t_fly0, code = {}, None, EXIT_OK
    while True:
        f.executor.spin_once(timeout_sec=0.05)
        f.monitor.drain()
        died = [c for c in f.children if c.poll() is not None]
        helpers = f.net.dead_helpers()
        if died or helpers:
            for c in died:
                print(f"\ntsquad launch: node {c.spec.fqn} died (exit code {c.poll()}):\n{c.tail()}", file=sys.stderr)
            for h in helpers:
                print(f"\ntsquad launch: the {h} died (see {f.log_dir})", file=sys.stderr)
            code = EXIT_NODE_FAILED
            break
        now = time.time_ns()
        if now >= t0 and t_fly0 is None:
            t_fly0 = time.monotonic()
            cpu0 = {c.spec.fqn: cpu_seconds(c.pid) for c in f.children}
        t = (now - t0) / 1e9
        if not f.quiet and t_fly0 is not None:
            prog.show(min(t, f.duration), 1.0, f.monitor.status)
        if now >= end:
            break
    # wall time from t0 (the clock owner is the wall itself: ~1 unless the launcher fell behind)
    f.wall_fly = max(1e-9, (time.time_ns() - t0) / 1e9 - TAIL_S)
    f.sim_flown = f.duration          # the flight it watched (the real-time factor says if it fell behind)
    cpu_wall = time.monotonic() - (t_fly0 or time.monotonic())
    if t_fly0 is not None and cpu_wall > 0:
        f.cpu_pct = {c.spec.fqn: round(100.0 * (cpu_seconds(c.pid) - cpu0[c.spec.fqn]) / cpu_wall, 2)
                     for c in f.children if c.spec.fqn in cpu0 and c.poll() is None}
    if not f.quiet:
        prog.show(min((time.time_ns() - t0) / 1e9, f.duration), 1.0, f.monitor.status(), force=True)
        prog.done()
    return code
