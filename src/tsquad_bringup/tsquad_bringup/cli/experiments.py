"""``tsquad validate``, ``tsquad step`` and ``tsquad sine``: the thesis's chapter 3-4 experiments."""
from __future__ import annotations

import argparse
import json
import sys

from tsquad_dynamics.plant import PLANTS

OPS_HELP = "operating-point set: original (Tables 3.1-3.3), uniform (Tables 3.5-3.6) or a path"


def _triple(text: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z in metres, got {text!r}") from None
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers, got {text!r}")
    return vals  # type: ignore[return-value]


def _common(p: argparse.ArgumentParser, plant: bool = True) -> None:
    p.add_argument("--ops", default="original", help=OPS_HELP + " (default: original)")
    if plant:
        p.add_argument("--plant", choices=PLANTS, default="nonlinear",
                       help="simulated plant: nonlinear (eq. 3.2), ts (T-S model) or mujoco (the rigid body on "
                       "MuJoCo, docs/physics.md) (default: nonlinear)")
        p.add_argument("--vehicle", default=None, metavar="NAME|PATH",
                       help="thesis (default) | crazyflie | iris (config/vehicles) or a vehicle params file")
    p.add_argument("--out", required=True, help="output folder for plots, trajectory.csv and metrics.json")


def _controller(p: argparse.ArgumentParser) -> None:
    from tsquad_controller.names import OFFLINE_CONTROLLERS
    p.add_argument("--controller", choices=OFFLINE_CONTROLLERS, default="pdc",
                   help="pdc: the thesis's PDC-LQR (eq. 4.5); pdc_i: PDC-LQR with integral action "
                   "(docs/integral.md); lqr_hover: one LQR designed at hover; pid: cascaded "
                   "position-velocity-attitude-rate PID (docs/robustness.md) (default: pdc, the thesis's "
                   "chapter 4)")


def _run(fn):
    def wrapped(args):
        metrics = fn(args)     # ConfigError / FloatingPointError: exit codes 2 / 3 from tsquad's main
        print(json.dumps({k: v for k, v in metrics.items() if not isinstance(v, (list, dict))}, indent=2))
        print(f"wrote {args.out}/metrics.json", file=sys.stderr)
        return 0
    return wrapped


def _ex():
    # imported when an experiment runs, not when the parser is built: ~2 s of scipy.signal,
    # matplotlib and numba that every other tsquad command (tsquad launch ...) paid at start-up
    from tsquad_controller import experiments
    return experiments


def register(sub) -> None:
    p = sub.add_parser("validate", help="PRBS validation of the T-S model against the nonlinear model",
                       description="Feed the same PRBS rotor speeds (eq. 3.18) to the nonlinear and "
                       "the T-S model from hover, open loop; plot and score them state by state.")
    _common(p, plant=False)
    p.set_defaults(func=_run(lambda a: _ex().validate_experiment(a.ops, a.out)))

    p = sub.add_parser("step", help="step response (thesis section 4.4.1 a)",
                       description="Step from rest at the origin to a target position and yaw.")
    _common(p)
    p.add_argument("--target", type=_triple, default=None, metavar="X,Y,Z",
                   help="target position in m (default from config/experiments.yaml: 3,4,5)")
    p.add_argument("--yaw-deg", type=float, default=None, metavar="PSI",
                   help="target yaw in degrees (default 60)")
    _controller(p)
    p.set_defaults(func=_run(lambda a: _ex().step_experiment(a.ops, a.plant, a.out, a.target, a.yaw_deg,
                                                          controller=a.controller, vehicle=a.vehicle)))

    p = sub.add_parser("sine", help="sinusoidal tracking (thesis section 4.4.1 b)",
                       description="Track r(t) = A sin(wt + phi) on x, y, z (config/experiments.yaml).")
    _common(p)
    _controller(p)
    p.set_defaults(func=_run(lambda a: _ex().sine_experiment(a.ops, a.plant, a.out, controller=a.controller,
                                                          vehicle=a.vehicle)))
