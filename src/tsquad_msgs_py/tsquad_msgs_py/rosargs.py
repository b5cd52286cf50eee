"""The ROS 2 command line: ``--ros-args -r a:=b -p name:=value --params-file FILE ... [--]``."""
from __future__ import annotations

import sys
from dataclasses import dataclass, field

import yaml

from .params_file import ConfigError


class RosArgsError(ConfigError):
    """Malformed ``--ros-args`` (a ConfigError: a node exits with code 2)."""

    def __init__(self, message: str):
        ValueError.__init__(self, message)
        self.path, self.field = None, None


@dataclass
class RosArgs:
    remaps: list = field(default_factory=list)           # (node_or_None, from, to)
    #: ordered parameter sources: ("file", path) or ("param", node_or_None, name, value)
    param_sources: list = field(default_factory=list)
    log_level: str | None = None
    enclave: str | None = None
    runtime: str | None = None                           # tsquad's --runtime flag, if given
    unknown: list = field(default_factory=list)

    def node_remap(self, key: str, node_name: str):
        """Value of ``__node``/``__ns`` (``__name`` is an alias of ``__node``)."""
        keys = ("__node", "__name") if key == "__node" else (key,)
        for node, src, dst in reversed(self.remaps):  # later (node-local) rules win
            if src in keys and (node is None or node == node_name):
                return dst
        return None

    def extend(self, other: "RosArgs") -> "RosArgs":
        return RosArgs(self.remaps + other.remaps, self.param_sources + other.param_sources,
                       other.log_level or self.log_level, other.enclave or self.enclave,
                       other.runtime or self.runtime, self.unknown + other.unknown)


def parse_value(text: str):
    """A ``-p`` value is YAML, as in rcl: ``1`` int, ``1.0`` double, ``true`` bool, ``[1, 2]`` array."""
    try:
        return yaml.safe_load(text) if text != "" else ""
    except yaml.YAMLError as exc:
        raise RosArgsError(f"cannot parse parameter value {text!r}: {exc}") from None


def split_rule(rule: str, what: str):
    if ":=" not in rule:
        raise RosArgsError(f"malformed {what} {rule!r}: expected [node:]name:=value")
    lhs, rhs = rule.split(":=", 1)
    node = None
    if ":" in lhs:
        node, lhs = lhs.split(":", 1)
    if not lhs:
        raise RosArgsError(f"malformed {what} {rule!r}: empty name")
    return node, lhs, rhs


def parse(args: list[str] | None) -> tuple[RosArgs, list[str]]:
    """Split ``args`` into (ROS arguments, the remaining non-ROS arguments)."""
    if args is None:
        args = sys.argv
    out, rest = RosArgs(), []
    i, in_ros = 0, False
    while i < len(args):
        a = args[i]
        if a == "--ros-args":
            in_ros = True
        elif in_ros and a == "--":
            in_ros = False
        elif not in_ros and (a == "--runtime" or a.startswith("--runtime=")):
            if a == "--runtime":
                if i + 1 >= len(args):
                    raise RosArgsError("--runtime needs a value: auto, rclpy or standalone")
                i += 1
                out.runtime = args[i]
            else:
                out.runtime = a.split("=", 1)[1]
        elif in_ros:
            def value():
                nonlocal i
                if i + 1 >= len(args):
                    raise RosArgsError(f"{a} needs an argument")
                i += 1
                return args[i]
            if a in ("-r", "--remap"):
                node, src, dst = split_rule(value(), "remap rule")
                out.remaps.append((node, src, dst))
            elif a in ("-p", "--param"):
                node, name, val = split_rule(value(), "parameter")
                out.param_sources.append(("param", node, name, parse_value(val)))
            elif a == "--params-file":
                out.param_sources.append(("file", value()))
            elif a == "--log-level":
                out.log_level = value().split(":=")[-1]
            elif a == "-e" or a == "--enclave":
                out.enclave = value()
            elif a.startswith("--disable-") or a.startswith("--enable-"):
                pass
            else:
                out.unknown.append(a)
        else:
            rest.append(a)
        i += 1
    return out, rest


def remove_ros_args(args: list[str] | None = None) -> list[str]:
    """Like ``rclpy.utilities.remove_ros_args``."""
    return parse(args)[1]
