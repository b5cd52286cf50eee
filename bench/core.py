"""Benchmark: vehicle-steps per second of one closed-loop step (PDC + RK4 of the nonlinear model).

    python bench/core.py [--ops original|uniform] [--seconds S]

One core (BLAS threads pinned to 1; the compiled kernel is single-threaded).
Prints a line per case and, last, one JSON object:
{"vehicle_steps_per_s": {"1": ..., "4": ..., "100": ..., "1000": ..., "10000": ...},
 "numpy_vehicle_steps_per_s": {...}, "ops": ..., "backend": ...}
The result is appended to bench/results/core.jsonl (bench/results.py).
Targets (issue "numeric core"): >= 3,000,000 at N = 1000, >= 50,000 at N = 1.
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

from tsquad_controller.closed_loop import make_closed_loop  # noqa: E402

SIZES = (1, 4, 100, 1000, 10000)


def rate(loop, n: int, seconds: float, repeats: int = 5) -> float:
    """Best of ``repeats`` timings of ~``seconds``/repeats each, in vehicle-steps per second."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(n, 12)) * 0.1          # near hover, as in flight
    x[:, [6, 8, 10]] += rng.uniform(-5, 5, size=(n, 3))
    ref = np.zeros((n, 12))
    out = np.empty_like(x)
    loop.step(x, ref, 1e-3, out=out)            # compile / warm up
    t0 = time.perf_counter()
    loop.step(x, ref, 1e-3, out=out)
    per = max(time.perf_counter() - t0, 1e-7)
    iters = max(3, int(seconds / repeats / per))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(iters):
            loop.step(x, ref, 1e-3, out=out)
            x, out = out, x
        best = min(best, (time.perf_counter() - t0) / iters)
    return n / best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ops", default="original")
    ap.add_argument("--seconds", type=float, default=1.0, help="time budget per case")
    args = ap.parse_args(argv)
    fast = make_closed_loop(args.ops, "nonlinear", backend="auto")
    ref = make_closed_loop(args.ops, "nonlinear", backend="numpy")
    result = {"vehicle_steps_per_s": {}, "numpy_vehicle_steps_per_s": {}, "ops": args.ops,
              "backend": fast.backend, "python": sys.version.split()[0]}
    for n in SIZES:
        r = rate(fast, n, args.seconds)
        result["vehicle_steps_per_s"][str(n)] = round(r)
        rn = rate(ref, n, args.seconds / 2, repeats=3)
        result["numpy_vehicle_steps_per_s"][str(n)] = round(rn)
        print(f"N={n:>5}: {fast.backend} {r:12,.0f} vehicle-steps/s   numpy {rn:12,.0f}", file=sys.stderr)
    emit("core", result, None if argv is None else ["bench/core.py", *argv])
    return 0


if __name__ == "__main__":
    sys.exit(main())
