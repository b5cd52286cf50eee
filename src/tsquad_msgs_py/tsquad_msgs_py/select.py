"""Which runtime to use: ``auto`` (rclpy if importable, else standalone), ``rclpy`` or ``standalone``.

Order of precedence: ``rt.init(runtime=...)`` > ``--runtime NAME`` in the
process arguments (outside ``--ros-args``) > ``$TSQUAD_RUNTIME`` > ``auto``.
Messages are bound when :mod:`tsquad_msgs_py.msg` is first imported, from
``--runtime`` / ``$TSQUAD_RUNTIME``; a launcher should therefore set the
environment variable for its children.
"""
from __future__ import annotations

import importlib.util
import os
import sys

ENV_VAR = "TSQUAD_RUNTIME"
CHOICES = ("auto", "rclpy", "standalone")


def rclpy_available() -> bool:
    try:
        return importlib.util.find_spec("rclpy") is not None
    except (ImportError, ValueError):
        return False


def _argv_runtime(argv) -> str | None:
    argv = sys.argv if argv is None else argv
    in_ros = False
    for i, a in enumerate(argv):
        if a == "--ros-args":
            in_ros = True
        elif a == "--":
            in_ros = False
        elif not in_ros and a == "--runtime" and i + 1 < len(argv):
            return argv[i + 1]
        elif not in_ros and a.startswith("--runtime="):
            return a.split("=", 1)[1]
    return None


def requested(explicit: str | None = None, argv=None) -> str:
    choice = explicit or _argv_runtime(argv) or os.environ.get(ENV_VAR) or "auto"
    choice = choice.strip().lower()
    if choice not in CHOICES:
        raise ValueError(f"unknown runtime {choice!r} (from {'argument' if explicit else ENV_VAR}); "
                         f"choose one of {', '.join(CHOICES)}")
    return choice


def resolve(explicit: str | None = None, argv=None) -> str:
    """The concrete runtime name, ``rclpy`` or ``standalone``."""
    choice = requested(explicit, argv)
    if choice == "auto":
        return "rclpy" if rclpy_available() else "standalone"
    if choice == "rclpy" and not rclpy_available():
        raise RuntimeError("runtime 'rclpy' requested but rclpy is not importable "
                           "(source a ROS 2 Jazzy setup.bash, or use TSQUAD_RUNTIME=standalone)")
    return choice


def add_argument(parser) -> None:
    """Add ``--runtime {auto,rclpy,standalone}`` to an argparse parser (for launchers)."""
    parser.add_argument("--runtime", choices=CHOICES, default=None,
                        help=f"node runtime (default: ${ENV_VAR} or auto = rclpy if importable)")
