"""ROS 2 name rules: validation, expansion (relative, ``~``) and remapping."""
from __future__ import annotations

import re

_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class InvalidNameError(ValueError):
    pass


def validate_node_name(name: str) -> str:
    if not _TOKEN.match(name or ""):
        raise InvalidNameError(f"invalid node name {name!r}: use letters, digits and '_', not starting with a digit")
    return name


def normalize_namespace(ns: str | None) -> str:
    ns = (ns or "").strip()
    if ns in ("", "/"):
        return "/"
    if not ns.startswith("/"):
        ns = "/" + ns
    ns = ns.rstrip("/")
    for tok in ns[1:].split("/"):
        if not _TOKEN.match(tok):
            raise InvalidNameError(f"invalid namespace {ns!r} (token {tok!r})")
    return ns


def fully_qualified_node_name(ns: str, name: str) -> str:
    return ("" if ns == "/" else ns) + "/" + name


def expand_topic_name(topic: str, node_name: str, ns: str) -> str:
    """``foo`` -> ``/ns/foo``; ``~/foo`` -> ``/ns/node/foo``; ``/foo`` unchanged."""
    if not topic:
        raise InvalidNameError("empty topic name")
    if topic.startswith("~"):
        rest = topic[1:].lstrip("/")
        base = fully_qualified_node_name(ns, node_name)
        out = base + ("/" + rest if rest else "")
    elif topic.startswith("/"):
        out = topic
    else:
        out = ("" if ns == "/" else ns) + "/" + topic
    out = out.rstrip("/") if len(out) > 1 else out
    for tok in out[1:].split("/"):
        if not _TOKEN.match(tok):
            raise InvalidNameError(f"invalid topic name {topic!r} (token {tok!r} in {out!r})")
    return out


def remap_topic(expanded: str, node_name: str, ns: str, rules) -> str:
    """Apply the first matching ``from:=to`` rule (rules: iterable of (node_or_None, from, to))."""
    for node, src, dst in rules:
        if src.startswith("__"):
            continue
        if node is not None and node != node_name:
            continue
        if expand_topic_name(src, node_name, ns) == expanded:
            return expand_topic_name(dst, node_name, ns)
    return expanded


def ros_to_dds_topic(name: str, prefix: str = "rt") -> str:
    """ROS topic ``/a/b`` -> DDS topic ``rt/a/b``."""
    return prefix + name


def dds_to_ros_topic(dds_name: str) -> str | None:
    if dds_name.startswith("rt/"):
        return dds_name[2:]
    return None
