"""The ``tsquad`` command: one entry point, one subcommand module per job.

Each subcommand module (``tsquad_bringup.cli.<name>``) exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable
taking the parsed namespace and returning an exit code).
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys

#: every subcommand provider, in help order
SUBCOMMAND_MODULES = (
    "tsquad_bringup.cli.experiments",  # validate, step, sine
    "tsquad_bringup.cli.compare",       # compare (before formation: it owns the name)
    "tsquad_bringup.cli.formation",     # formation
    "tsquad_bringup.cli.physics",       # physics (eq. 3.2 against MuJoCo, docs/physics.md)
    "tsquad_bringup.cli.sweep",         # sweep (robustness studies)
    "tsquad_bringup.cli.launch",        # launch (the node graph)
    "tsquad_bringup.cli.topic",           # topic list/echo/hz
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tsquad",
        description="T-S fuzzy PDC-LQR quadrotor formation: experiments, offline fleet "
        "simulation, the node graph launcher and topic inspection.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            # A subcommand whose package is not installed is left out, not fatal.
            if exc.name and name.startswith(exc.name.split(".")[0]):
                continue
            raise
        module.register(sub)
    return parser


_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def attach_negative_values(argv: list[str]) -> list[str]:
    """``--target -2,1,3`` -> ``--target=-2,1,3``: argparse takes a value that starts with '-' and
    is not a plain number for an option, so every option given a negative number (or a list of
    numbers starting with one) as its next word gets it attached."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("-") and not _NEGATIVE.match(a) and "=" not in a and i + 1 < len(argv) \
                and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(attach_negative_values(list(sys.argv[1:] if argv is None else argv)))
    from tsquad_msgs_py.params_file import ConfigError

    # one place maps the project's expected failures to exit codes for every subcommand
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"tsquad {args.command}: {exc}", file=sys.stderr)
        return 2
    except FloatingPointError as exc:
        print(f"tsquad {args.command}: simulation diverged: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
