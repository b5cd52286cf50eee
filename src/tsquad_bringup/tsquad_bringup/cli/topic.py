"""``tsquad topic list | echo TOPIC [--once] | hz TOPIC``: inspect any ROS 2 / tsquad graph on
the DDS domain without ROS 2 installed (uses Cyclone DDS directly, loopback unless CYCLONEDDS_URI says otherwise)."""
from __future__ import annotations

import argparse
import math
import sys
import time

from tsquad_msgs_py import defs, names


def register(subparsers) -> None:
    p = subparsers.add_parser("topic", help="list, echo and measure ROS 2 topics (no ROS 2 needed)")
    sub = p.add_subparsers(dest="topic_command", metavar="SUBCOMMAND")
    sub.required = True
    pl = sub.add_parser("list", help="topics with publishers or subscribers on the domain")
    pl.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    pl.add_argument("--spin-time", type=float, default=1.0, help="seconds to wait for discovery (default 1)")
    pl.set_defaults(func=cmd_list)
    pe = sub.add_parser("echo", help="print messages of a topic as YAML")
    pe.add_argument("topic")
    pe.add_argument("--once", action="store_true", help="print one message and exit")
    pe.add_argument("--timeout", type=float, default=None, help="give up after this many seconds")
    pe.add_argument("--qos-reliability", choices=("best_effort", "reliable"), default=None)
    pe.set_defaults(func=cmd_echo)
    ph = sub.add_parser("hz", help="print the receive rate of a topic")
    ph.add_argument("topic")
    ph.add_argument("--window", "-w", type=int, default=10000, help="samples in the statistics window")
    ph.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    ph.set_defaults(func=cmd_hz)


# --- DDS helpers -------------------------------------------------------------------------
def _participant():
    from tsquad_msgs_py.standalone.config import domain_id, ensure_cyclonedds_uri
    ensure_cyclonedds_uri()
    from cyclonedds.domain import DomainParticipant
    return DomainParticipant(domain_id())


def _endpoints(dp, spin_time: float, want_topic: str | None = None):
    """{dds_topic: [(kind, type_name, qos)]}, gathered for spin_time (or until want_topic has a publisher)."""
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
    from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
    readers = {"pub": BuiltinDataReader(dp, BuiltinTopicDcpsPublication),
               "sub": BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)}
    ws = WaitSet(dp)
    conds = [ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Alive) for r in readers.values()]
    for c in conds:
        ws.attach(c)
    found: dict = {}
    deadline = time.monotonic() + spin_time
    while True:
        for kind, r in readers.items():
            for s in r.read(1000):
                if getattr(s, "topic_name", None):
                    entry = (kind, s.type_name, s.qos, s.key)
                    lst = found.setdefault(s.topic_name, [])
                    if all(e[3] != s.key for e in lst):
                        lst.append(entry)
        if want_topic and any(e[0] == "pub" for e in found.get(want_topic, [])):
            break
        left = deadline - time.monotonic()
        if left <= 0:
            break
        ws.wait(int(min(left, 0.1) * 1e9))
    return found


def cmd_list(args) -> int:
    dp = _participant()
    found = _endpoints(dp, args.spin_time)
    rows = []
    for dds_name, eps in found.items():
        ros = names.dds_to_ros_topic(dds_name)
        if ros is None:
            continue
        types = sorted({defs.ros_type_from_dds(e[1]) or e[1] for e in eps})
        rows.append((ros, types))
    for ros, types in sorted(rows):
        print(f"{ros} [{', '.join(types)}]" if args.show_types else ros)
    return 0


def _reader_for(dp, topic: str, timeout: float | None, reliability: str | None):
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from tsquad_msgs_py import qos as Q
    from tsquad_msgs_py import typehash
    from tsquad_msgs_py.idl import message_class
    ros_topic = names.expand_topic_name(topic, "tsquad_topic", "/")
    dds = names.ros_to_dds_topic(ros_topic)
    found = _endpoints(dp, 1e9 if timeout is None else timeout, want_topic=dds)
    pubs = [e for e in found.get(dds, []) if e[0] == "pub"]
    if not pubs:
        print(f"no publisher on {ros_topic} (waited {timeout} s)", file=sys.stderr)
        return None, None
    ros_type = defs.ros_type_from_dds(pubs[0][1])
    if ros_type not in defs.MESSAGES:
        print(f"topic {ros_topic} has type {ros_type or pubs[0][1]}, which tsquad does not know", file=sys.stderr)
        return None, None
    profiles = [Q.from_dds(e[2]) for e in pubs]
    rel = Q.ReliabilityPolicy.RELIABLE if all(p.reliability == Q.ReliabilityPolicy.RELIABLE for p in profiles) \
        else Q.ReliabilityPolicy.BEST_EFFORT
    if reliability:
        rel = Q.ReliabilityPolicy.RELIABLE if reliability == "reliable" else Q.ReliabilityPolicy.BEST_EFFORT
    dur = Q.DurabilityPolicy.TRANSIENT_LOCAL if all(
        p.durability == Q.DurabilityPolicy.TRANSIENT_LOCAL for p in profiles) else Q.DurabilityPolicy.VOLATILE
    cls = message_class(ros_type)
    t = Topic(dp, dds, cls)
    reader = DataReader(dp, t, qos=Q.to_dds(Q.QoSProfile(depth=100, reliability=rel, durability=dur),
                                            typehash.user_data(ros_type)))
    return reader, ros_topic


def _samples(dp, reader, timeout):
    from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
    ws = WaitSet(dp)
    ws.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        left = None if deadline is None else deadline - time.monotonic()
        if left is not None and left <= 0:
            return
        ws.wait(int((0.5 if left is None else min(left, 0.5)) * 1e9))
        now = time.monotonic()
        for s in reader.take(256):
            info = getattr(s, "sample_info", None)
            if info is not None and info.valid_data:
                yield now, s


def cmd_echo(args) -> int:
    from tsquad_msgs_py.echo_format import message_to_yaml
    dp = _participant()
    reader, _ = _reader_for(dp, args.topic, args.timeout, args.qos_reliability)
    if reader is None:
        return 1
    for _, msg in _samples(dp, reader, args.timeout):
        sys.stdout.write(message_to_yaml(msg) + "---\n")
        sys.stdout.flush()
        if args.once:
            return 0
    return 0 if not args.once else 1


def cmd_hz(args) -> int:
    dp = _participant()
    reader, ros_topic = _reader_for(dp, args.topic, args.duration, "best_effort")
    if reader is None:
        return 1
    stamps: list = []
    last_print = time.monotonic()
    stop = None if args.duration is None else time.monotonic() + args.duration
    for now, _ in _samples(dp, reader, None if stop is None else max(stop - time.monotonic(), 0)):
        stamps.append(now)
        del stamps[:-args.window - 1]
        if now - last_print >= 1.0 and len(stamps) > 2:
            last_print = now
            _print_rate(stamps)
    if len(stamps) > 2:
        _print_rate(stamps)
    return 0


def _print_rate(stamps):
    d = [b - a for a, b in zip(stamps, stamps[1:])]
    mean = sum(d) / len(d)
    std = math.sqrt(sum((x - mean) ** 2 for x in d) / len(d))
    print(
        f"average rate: {1.0 / mean:.3f}\n\tmin: {min(d):.3f}s max: {max(d):.3f}s std dev: {std:.5f}s "
        f"window: {len(d) + 1}",
        flush=True,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="tsquad")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
