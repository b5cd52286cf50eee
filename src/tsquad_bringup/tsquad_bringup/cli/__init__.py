"""The ``tsquad`` command: one entry point, one subcommand module per job.

Each subcommand lives next to the code it drives and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable
taking the parsed namespace and returning an exit code).
"""
from __future__ import annotations

import argparse
import importlib
import sys

#: every subcommand provider, in help order
SUBCOMMAND_MODULES = (
    "tsquad_bringup.cli.experiments",  # validate, step, sine
    "tsquad_bringup.cli.compare",       # compare (before formation: it owns the name)
    "tsquad_bringup.cli.formation",     # formation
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
