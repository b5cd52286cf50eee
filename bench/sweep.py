"""Benchmark: robustness-sweep throughput (``tsquad_controller.sweep_kernel.run_batch``).

    python bench/sweep.py [--cases N] [--controller pdc|pdc_i|lqr_hover|pid] [--ops original|uniform] [--seconds S]

N cases (default 1000) of the default step, each one vehicle, with everything on: per-case
parameter errors (±30 % mass, ±10 % inertia, ±5 % thrust factor, ±10 % drag factor),
moderate Dryden turbulence (MIL-F-8785C, W20 = 30 kt) on the rotor-drag model, odometry noise
and bias, 20 ms motor lag and 5 ms delay (``config/disturbances.yaml`` sweep section). One
core (the kernel is single-threaded). Times the kernel only (case generation is reported
separately), best of ``--repeats``, per wall second and per CPU second of the process (on a
shared machine the wall figure is what the scheduler left us). Prints a line per repetition and, last, one JSON object:
{"vehicle_steps_per_s": ..., "cases_per_s": ..., ...}, also appended to bench/results/sweep.jsonl.
Target (issue 11): >= 2,000,000 at N >= 1000.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
from results import emit  # noqa: E402  (bench/ is on sys.path: this file is run as a script)

from tsquad_controller import sweep  # noqa: E402
from tsquad_dynamics.wind import W20_PRESETS  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--controller", default="pdc", choices=("pdc", "pdc_i", "lqr_hover", "pid"))
    ap.add_argument("--ops", default="original")
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per case")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    from dataclasses import replace

    from tsquad_controller.experiment_config import load_experiment_config
    from tsquad_controller.pdc import load_controller_config
    from tsquad_dynamics.disturbances import load_disturbances
    from tsquad_dynamics.params import load_quad_params

    cfg = sweep.load_sweep_config()
    cfg = replace(cfg, duration_s=args.seconds, success_after_s=min(cfg.success_after_s, 0.5 * args.seconds))
    wind_cfg = replace(load_disturbances().wind, enabled=True)
    exp = load_experiment_config()
    rng = np.random.default_rng(0)
    cases = [sweep.Case("grid_step", "step", float(rng.uniform(-0.3, 0.3)), W20_PRESETS["moderate"], (i, 0), True)
             for i in range(args.cases)]
    design, ctrl_cfg = load_quad_params(), load_controller_config()
    n_steps = int(round(args.seconds / sweep.DT))
    sweep.run_batch(cases[:2], args.controller, args.ops, cfg, design, wind_cfg, exp, ctrl_cfg)   # compile
    best, best_cpu, gen = float("inf"), float("inf"), 0.0
    for r in range(args.repeats):
        t0 = time.perf_counter()
        cols, wall = sweep.run_batch(cases, args.controller, args.ops, cfg, design, wind_cfg, exp, ctrl_cfg)
        gen = time.perf_counter() - t0 - wall
        best = min(best, wall)
        best_cpu = min(best_cpu, cols["kernel_cpu_s"])
        print(f"repeat {r}: kernel {wall:.3f} s ({args.cases * n_steps / wall:,.0f} vehicle-steps/s), "
              f"case generation {gen:.3f} s; success {np.mean(cols['success']):.2f}", file=sys.stderr)
    emit("sweep", {"vehicle_steps_per_s": round(args.cases * n_steps / best),
                      "vehicle_steps_per_cpu_s": round(args.cases * n_steps / best_cpu),
                      "cases_per_s": round(args.cases / best * args.seconds / 10.0, 1),
                      "cases_per_s_note": "cases of the 10 s default step per second (kernel)",
                      "n_cases": args.cases, "simulated_s_per_case": args.seconds,
                      "controller": args.controller, "ops": args.ops, "case_generation_s": round(gen, 3),
                      "python": sys.version.split()[0]}, None if argv is None else ["bench/sweep.py", *argv])
    return 0


if __name__ == "__main__":
    sys.exit(main())
