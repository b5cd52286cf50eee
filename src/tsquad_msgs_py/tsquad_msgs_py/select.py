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


_IMPORT_ERROR: list = []   # cached result of the one real import attempt: [] = not tried, [None] = fine


def _rclpy_import_error() -> str | None:
    """Why ``import rclpy`` fails though rclpy is on sys.path (None if it imports).

    ``find_spec`` only sees the package; its C extension also needs the ROS 2 libraries
    (LD_LIBRARY_PATH from setup.bash), e.g. with only PYTHONPATH pointing into an install."""
    if not _IMPORT_ERROR:
        try:
            importlib.import_module("rclpy")
            _IMPORT_ERROR.append(None)
        except ImportError as exc:
            _IMPORT_ERROR.append(f"{type(exc).__name__}: {exc}".splitlines()[0])
    return _IMPORT_ERROR[0]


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
        if not rclpy_available():
            return "standalone"
        err = _rclpy_import_error()
        if err is not None:
            if not _IMPORT_ERROR[1:]:   # warn once per process
                _IMPORT_ERROR.append("warned")
                print(f"tsquad: rclpy is on the path but cannot be imported ({err}); using the standalone "
                      f"runtime (source the ROS 2 setup.bash, or set {ENV_VAR}=standalone)", file=sys.stderr)
            return "standalone"
        return "rclpy"
    if choice == "rclpy" and not rclpy_available():
        raise RuntimeError("runtime 'rclpy' requested but rclpy is not importable "
                           "(source a ROS 2 Jazzy setup.bash, or use TSQUAD_RUNTIME=standalone)")
    if choice == "rclpy" and _rclpy_import_error() is not None:
        raise RuntimeError(f"runtime 'rclpy' requested but rclpy is not importable: {_rclpy_import_error()} "
                           "(source a ROS 2 Jazzy setup.bash, or use TSQUAD_RUNTIME=standalone)")
    return choice


def add_argument(parser) -> None:
    """Add ``--runtime {auto,rclpy,standalone}`` to an argparse parser (for launchers)."""
    parser.add_argument("--runtime", choices=CHOICES, default=None,
                        help=f"node runtime (default: ${ENV_VAR} or auto = rclpy if importable)")
