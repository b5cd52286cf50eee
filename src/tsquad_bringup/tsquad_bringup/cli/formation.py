"""``tsquad formation``: the Chapter 5 flights offline (``tsquad compare`` lives in ``cli_compare``)."""
from __future__ import annotations

import argparse
import json
import math
import sys


def _formation(args: argparse.Namespace) -> int:
    from tsquad_formation.experiment import run_formation

    wind = None
    if args.wind:
        from tsquad_dynamics.disturbances import disturbances_for

        wind = disturbances_for(args.wind).wind      # ConfigError: exit 2 from tsquad's main
        if args.wind_correlation:
            from dataclasses import replace
            wind = replace(wind, correlation=args.wind_correlation)
    try:
        chosen = _defaults(args)
        comm = _comm(args, chosen["compensation"])
        m = run_formation(args.scenario, args.ops, args.out, followers=args.followers, radius=args.radius,
                          starts=args.starts,
                          progress=not args.no_progress, plots=not args.no_plots, wind=wind,
                          controller=chosen["controller"], comm=comm, k_spacing=chosen["k_spacing"],
                          law=chosen["law"], anchor_time_s=args.anchor_time, plant=args.plant, vehicle=args.vehicle)
    except ValueError as exc:   # bad scenario values (ConfigError is one); divergence: tsquad's main
        print(f"tsquad formation: {exc}", file=sys.stderr)
        return 2
    keys = ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m", "leader_tracking_rms_m",
            "settle_time_s", "ripple", "real_time_factor")
    keys += tuple(k for k in ("landed", "touchdown_speed_max_m_s", "bounce_max_m") if k in m)
    # as in metrics.json: inf/NaN -> null (settle_time_s null = never settled)
    print(json.dumps({k: None if isinstance(m[k], float) and not math.isfinite(m[k]) else m[k] for k in keys}))
    if m.get("metrics_window_note"):
        print(f"tsquad formation: {m['metrics_window_note']}", file=sys.stderr)
    print(f"wrote {args.out}/metrics.json, trajectories.csv and plots", file=sys.stderr)
    return 0


def _defaults(args) -> dict:
    """The flight's choices: ``--controller`` / ``--law`` / ``--spacing-spring`` / ``--delay-compensation``,
    else the scenario file's own ``law`` / ``k_spacing`` (None: keep the file's), else
    config/experiments.yaml ``formation.*``."""
    from tsquad_controller.experiment_config import load_formation_defaults
    from tsquad_msgs_py.params_file import load_fields
    d = load_formation_defaults()
    try:
        own = load_fields(args.scenario, "scenarios")
        has = own.has
    except (ValueError, OSError):
        has = bool                      # a bad file: run_formation reports it
    return {"controller": args.controller or d.controller,
            "law": args.law if args.law is not None else (None if has("law") else d.law),
            "k_spacing": args.spacing_spring if args.spacing_spring is not None else
            (None if has("k_spacing") else d.k_spacing),
            "compensation": args.delay_compensation or d.delay_compensation}


def _comm(args, compensation: str = "none"):
    """The network model of ``--comm-*`` (None when every impairment is 0 and no compensation is
    asked: the law reads the fleet's state at once, exactly as before); ``compensation`` when
    ``--delay-compensation`` is not given (``formation.delay_compensation``)."""
    from tsquad_formation.delay import graph_comm_settings

    asked = (args.comm_delay, args.comm_jitter, args.comm_loss)
    if not any(asked) and args.delay_compensation is None and args.input_timeout is None:
        return None
    return graph_comm_settings(args.comm_delay, args.comm_jitter, args.comm_loss,
                               args.delay_compensation or compensation, args.comm_seed, timeout_s=args.input_timeout)


def register(subparsers) -> None:
    """Add the ``formation`` subcommand."""
    from tsquad_controller.names import OFFLINE_CONTROLLERS
    from tsquad_dynamics.plant import PLANTS
    from tsquad_formation.offsets import LAWS
    from tsquad_formation.scenario import STARTS, STARTS_HELP
    p = subparsers.add_parser("formation", help="leader-follower potential-field formation flight (thesis ch. 5)",
                              description="Fly a leader and n followers in formation on the nonlinear plant; "
                              "write plots, trajectories.csv and metrics.json into --out.")
    p.add_argument("--scenario", required=True, help="x | xy | xyz | sine | PATH to a scenario file")
    p.add_argument("--ops", default="original", help="operating-point set: original | uniform | PATH")
    p.add_argument("--followers", type=int, default=None, help="number of followers (random seeded starts)")
    p.add_argument("--starts", choices=STARTS, default="auto", help=STARTS_HELP)
    p.add_argument("--radius", type=float, default=None, help="formation radius R, m")
    p.add_argument("--plant", choices=PLANTS, default="nonlinear",
                   help="every vehicle's plant: nonlinear (eq. 3.2, default), ts or mujoco (docs/physics.md)")
    p.add_argument("--vehicle", default=None, metavar="NAME|PATH",
                   help="thesis (default) | crazyflie | iris (config/vehicles) or a vehicle params file")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--wind", default=None, metavar="PRESET|FILE",
                   help="fly in wind: light | moderate | severe (MIL-F-8785C W20, config/disturbances.yaml "
                   "otherwise) or a disturbances params file (default: still air)")
    p.add_argument("--wind-correlation", choices=("shared", "independent"), default=None,
                   help="one turbulence velocity for all vehicles (shared, default) or one field each")
    p.add_argument("--controller", choices=OFFLINE_CONTROLLERS, default=None,
                   help="control law of every vehicle: pdc (eq. 4.5), pdc_i (with integral action, "
                   "docs/integral.md), baselines (docs/robustness.md) (default: config/experiments.yaml "
                   "formation.controller)")
    p.add_argument("--law", choices=LAWS, default=None,
                   help="offset law: thesis (as printed) or anchored (docs/formation.md) (default: the "
                   "scenario's law, else config/experiments.yaml formation.law)")
    p.add_argument("--anchor-time", type=float, default=None, metavar="S",
                   help="the anchored law's time constant T_a, s (default: the scenario's anchor_time_s, 1.0)")
    p.add_argument("--spacing-spring", type=float, default=None, metavar="K",
                   help="k_spacing: the spacing spring beyond the thesis (0 = the law as printed; default: the "
                        "scenario's k_spacing, else config/experiments.yaml formation.k_spacing; docs/formation.md)")
    g = p.add_argument_group("network (docs/delay.md): the formation inputs - leader odometry and reference, "
                             "neighbour poses - per follower and message, at the graph's rates")
    g.add_argument("--comm-delay", type=float, default=0.0, metavar="S", help="one-way delay, s (default 0)")
    g.add_argument("--comm-jitter", type=float, default=0.0, metavar="S",
                   help="delay spread: uniform in delay ± jitter, s (default 0)")
    g.add_argument("--comm-loss", type=float, default=0.0, metavar="P", help="loss probability per message")
    g.add_argument("--delay-compensation", choices=("none", "predict"), default=None,
                   help="none: the law as printed on the newest inputs; predict: each input moved to now "
                   "(default: config/experiments.yaml formation.delay_compensation)")
    g.add_argument("--comm-seed", type=int, default=0, help="seed of the delays and losses")
    g.add_argument("--input-timeout", type=float, default=None, metavar="S",
                   help="inputs older than this are not used, s (default: formation_node's odom_timeout_s, "
                   "0.2 s; set it above delay + jitter)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.set_defaults(func=_formation)
