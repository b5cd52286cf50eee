"""``tsquad launch``: fly a formation scenario as a multi-process ROS 2 node graph."""
from __future__ import annotations

import argparse


def register(subparsers) -> None:
    from tsquad_controller.names import CONTROLLERS
    from tsquad_formation.scenario import STARTS, STARTS_HELP
    p = subparsers.add_parser(
        "launch", help="fly a scenario as a node graph (one process per vehicle)",
        description="Start dynamics/controller per vehicle, the leader, one formation node per follower, the "
        "markers and the lock-step clock as separate processes, fly the scenario, stop every node and write "
        "metrics.json (formation metrics + 'agreement' with the offline simulation of the graph) and plots. "
        "Exit code: 0 success, 1 a node failed, 2 bad input, 130 interrupted.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--scenario", default="x", help="x, xy, xyz, sine or a path to a scenario file")
    p.add_argument("--ops", default="original", help="operating-point set: original, uniform or a path")
    p.add_argument("--followers", type=int, default=None, help="override the scenario's follower count")
    p.add_argument("--starts", choices=STARTS, default="auto", help=STARTS_HELP)
    p.add_argument("--duration", type=float, default=None, help="sim seconds to fly (default: the scenario's)")
    p.add_argument("--runtime", choices=("auto", "rclpy", "standalone"), default="auto",
                   help="node runtime: rclpy if importable (auto) or the standalone Cyclone DDS runtime")
    p.add_argument("--record", default=None, metavar="FILE.mcap", help="record every topic to MCAP (ROS 2 CDR)")
    p.add_argument("--real-time-factor", type=float, default=None,
                   help="sim seconds per wall second (0: as fast as possible; default config/nodes/clock.yaml)")
    p.add_argument("--plant", choices=("nonlinear", "ts", "mujoco"), default="nonlinear", help="plant of dynamics_node")
    p.add_argument("--composition", default=None, metavar="{none,vehicle,fleet,split[:K]}",
                   help="processes: one per node (none), one per vehicle (the fastest layout that keeps "
                   "vehicles isolated), the whole fleet in one, or the vehicles spread over K processes "
                   "(split, default K = CPU cores; fastest, but a crash takes the process's vehicles down); "
                   "default: vehicle, or none with --fault/--faults (faults kill single nodes)")
    p.add_argument("--controller", choices=CONTROLLERS, default="pdc",
                   help="control law of every controller_node (baselines: docs/robustness.md)")
    p.add_argument("--delay-compensation", choices=("none", "predict"), default=None,
                   help="formation_node delay_compensation (unset: config/nodes/formation.yaml, none)")
    p.add_argument("--spacing-spring", type=float, default=None, metavar="K",
                   help="formation_node k_spacing: the spacing spring beyond the thesis (0 = the law as printed, "
                        "the scenario's default; 0.3 closes a spacing error in seconds: docs/formation.md)")
    p.add_argument("--input-timeout", type=float, default=None, metavar="S",
                   help="formation nodes' odom_timeout_s and max_stamp_age_s, s: above the link's delay + jitter")
    p.add_argument("--fault", action="append", default=[], metavar="KIND:TARGET@T[+D]",
                   help="inject a fault at sim time T (repeatable): kill:quadK[/NODE]@T, restart:quadK[/NODE]@T, "
                   "stop:quadK/NODE@T+D (SIGSTOP for D s), partition:quadK@T+D (needs --hosts netns); "
                   "docs/faults.md")
    p.add_argument("--faults", action="append", default=[], metavar="FILE.yaml",
                   help="faults from a file ('faults:' list of the same specs)")
    p.add_argument("--hosts", choices=("local", "netns"), default="local",
                   help="local: every node on this host's loopback; netns: each vehicle on its own network "
                   "namespace host, shared nodes on a ground host, joined by a bridge (root; docs/network.md)")
    p.add_argument("--clock", choices=("lockstep", "wall"), default=None,
                   help="lockstep /clock (default with --hosts local) or every node on its own wall clock "
                   "(implied by --hosts netns)")
    p.add_argument("--link", action="append", default=None, metavar="[HOST:]delay=150ms,jitter=20ms,loss=10%",
                   help="impair every vehicle host's link (or HOST's; repeatable); --hosts netns")
    p.add_argument("--partition", action="append", default=None, metavar="HOST@START+LENGTH",
                   help="cut HOST off the network from START for LENGTH, e.g. quad1@25s+3s (repeatable); "
                   "--hosts netns")
    p.add_argument("--clean", action="store_true",
                   help="remove what dead --hosts netns runs left (namespaces, their processes) and exit")
    p.add_argument("--out", default="out/launch", help="output directory")
    p.set_defaults(func=_run)


def _run(args) -> int:
    if args.clean:
        from tsquad_bringup.net.hosts import clean_command
        return clean_command()
    if args.starts == "ground":
        import sys
        print("tsquad launch: --starts ground flies offline only for now (tsquad formation --starts ground): the "
              "node graph has no ground constraint nor motor idle yet", file=sys.stderr)
        return 2
    from tsquad_bringup.launcher import LaunchOptions, run_launch
    return run_launch(LaunchOptions(
        args.scenario, ops=args.ops, followers=args.followers, starts=args.starts, duration=args.duration,
        runtime=args.runtime, record=args.record, out=args.out, real_time_factor=args.real_time_factor,
        plant=args.plant, composition=args.composition, hosts=args.hosts, clock=args.clock, links=args.link,
        partitions=args.partition, faults=args.fault, faults_files=args.faults,
        node_params=_node_params(args) or None))


def _node_params(args) -> dict:
    """Per-node parameter overrides from the options: the control law, and the formation nodes'
    delay compensation and input timeouts (docs/delay.md)."""
    out: dict = {}
    if args.controller != "pdc":
        out["controller"] = {"control_law": args.controller}
    form = {}
    if args.delay_compensation is not None:
        form["delay_compensation"] = args.delay_compensation
    if args.input_timeout is not None:
        form["odom_timeout_s"] = form["max_stamp_age_s"] = float(args.input_timeout)
    if args.spacing_spring is not None:
        form["k_spacing"] = float(args.spacing_spring)
    if form:
        out["formation"] = form
    return out
