"""``tsquad sweep``: Monte-Carlo and grid robustness studies (issue 11, docs/robustness.md)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _delay_sweep(args: argparse.Namespace) -> int:
    """``--study delay``: the formation law's delay margin offline (docs/delay.md)."""
    from tsquad_formation.delay_sweep import run_delay_sweep

    delays = [float(d) for d in args.delays_ms.split(",")] if args.delays_ms else None
    if delays is None:
        from tsquad_formation.delay_sweep import DEFAULT_DELAYS_MS as delays
    kw = {} if args.input_timeout is None else {"timeout_s": args.input_timeout}
    if args.graph_points:
        from tsquad_formation.delay_sweep import graph_point
        try:
            kw["graph_points"] = [graph_point(p) for p in args.graph_points]
        except ValueError as exc:
            print(f"tsquad sweep: --graph-points: {exc}", file=sys.stderr)
            return 2
    s = run_delay_sweep(args.out, cases=tuple(args.cases.split(",")), delays_ms=delays, jitter_ms=args.jitter_ms,
                        loss=args.loss, ops=args.ops, seeds=tuple(range(args.seeds)), plots=not args.no_plots,
                        progress=None if args.quiet else (lambda m: print(m, file=sys.stderr)), **kw)
    print(json.dumps({"delay_margin_ms": s["delay_margin_ms"], "per_case": s["per_case"], "at_150ms": s["at_150ms"]},
                     indent=1))
    print(json.dumps({"delay_margin_ms": s["delay_margin_ms"], "runs": s["runs"], "wall_s": round(s["wall_s"], 1)}))
    print(f"wrote {args.out}/delay_sweep.csv, metrics.json and delay_margin.png", file=sys.stderr)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    if args.study == "delay":
        return _delay_sweep(args)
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
    from tsquad_controller.names import OFFLINE_CONTROLLERS, STUDIES

    p = subparsers.add_parser("sweep", help="robustness study: uncertainty x disturbance x controller x ops set",
                              description="Fly every case of the study as one vehicle of a compiled batch; write "
                              "cases.csv, metrics.json, comparison.md and heat maps / distributions into --out.")
    p.add_argument("--study", choices=tuple(STUDIES) + ("delay",), default="robustness",
                   help="the study (default: robustness; delay: the formation's delay margin, docs/delay.md)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--config", default="disturbances",
                   help="params file with the sweep.* section (default: config/disturbances.yaml)")
    p.add_argument("--controller", nargs="+", choices=OFFLINE_CONTROLLERS, default=None,
                   help="only these controllers (default: all; pdc and pdc_i run with both operating-point sets)")
    p.add_argument("--seeds-per-cell", type=int, default=None, help="Monte-Carlo repetitions per grid cell")
    g = p.add_argument_group("--study delay")
    g.add_argument("--cases", default="x,xy,xyz", help="scenarios, comma-separated (default x,xy,xyz)")
    g.add_argument("--delays-ms", default=None, help="one-way delays, ms, comma-separated (default 0,25,...,600)")
    g.add_argument("--jitter-ms", type=float, default=20.0, help="delay spread ± ms (default 20)")
    g.add_argument("--loss", type=float, default=0.1, help="loss probability per message and link (default 0.1)")
    g.add_argument("--ops", default="original", help="operating-point set (default original)")
    g.add_argument("--seeds", type=int, default=1, help="realisations of the delays and losses per point")
    g.add_argument("--input-timeout", type=float, default=None,
                   help="formation input timeout, s (default 1.0: above every swept delay)")
    g.add_argument("--graph-points", nargs="+", default=None, metavar="METRICS_JSON",
                   help="metrics.json files of tsquad launch --hosts netns flights, drawn as markers over the "
                        "offline curves (and listed in metrics.json)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_sweep)
