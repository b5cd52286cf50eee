"""``tsquad sweep``: Monte-Carlo and grid robustness studies (issue 11, docs/robustness.md)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _sweep(args: argparse.Namespace) -> int:
    from tsquad_controller import sweep

    combos = sweep.COMBOS
    if args.controller:
        combos = tuple(c for c in combos if c[0] in args.controller)
    summary = sweep.run_study(args.out, args.study, config=args.config, combos=combos,
                              seeds_per_cell=args.seeds_per_cell, plots=not args.no_plots,
                              progress=None if args.quiet else (lambda m: print(m, file=sys.stderr)))
    print((Path(args.out) / "comparison.md").read_text())
    print(json.dumps({"vehicle_steps_per_s": summary["throughput"]["vehicle_steps_per_s"],
                      "n_cases": summary["config"]["n_cases"]}))
    print(f"wrote {args.out}/cases.csv, metrics.json, comparison.md and plots", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    """Add the ``sweep`` subcommand."""
    from tsquad_controller.baselines import CONTROLLERS
    from tsquad_controller.sweep import STUDIES

    p = subparsers.add_parser("sweep", help="robustness study: uncertainty x disturbance x controller x ops set",
                              description="Fly every case of the study as one vehicle of a compiled batch; write "
                              "cases.csv, metrics.json, comparison.md and heat maps / distributions into --out.")
    p.add_argument("--study", choices=STUDIES, default="robustness", help="the study (default: robustness)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--config", default="disturbances",
                   help="params file with the sweep.* section (default: config/disturbances.yaml)")
    p.add_argument("--controller", nargs="+", choices=CONTROLLERS, default=None,
                   help="only these controllers (default: all; pdc runs with both operating-point sets)")
    p.add_argument("--seeds-per-cell", type=int, default=None, help="Monte-Carlo repetitions per grid cell")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_sweep)
