"""MuJoCo plant benchmark (issue 32 item 7): vehicle-steps/s and the thesis formation's real-time factor.

- N = 1, 10, 100, 1000 hovering vehicles (the thesis vehicle, rotor speeds held, the passive forces of
  ``mujoco_plant.passive_forces`` every step, 1 ms RK4): in one MuJoCo model holding N bodies
  (``MujocoFleet(v, N)``) and in N models of one body each; vehicle-steps/s of each, best of K;
- the thesis x case on MuJoCo (``run_formation(..., plant="mujoco")``, no plots or CSV) as a real-time
  factor (its simulation loop's wall time, and flight time over the CPU time of the whole call), and the
  same flight on the nonlinear plant's compiled loop.
Prints one line per run, then one JSON object on the last line.
Usage: python bench/mujoco.py [--repeat K] [--steps S]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

# this file is named mujoco.py: its folder must not shadow the mujoco package (it goes last on the path,
# where `results` is still found)
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE] + [_HERE]

import numpy as np  # noqa: E402
from results import emit  # noqa: E402

from tsquad_dynamics.mujoco_plant import MujocoFleet  # noqa: E402
from tsquad_dynamics.vehicles import load_vehicle  # noqa: E402


def hover_fleets(v, n: int, joint: bool) -> list[MujocoFleet]:
    fleets = [MujocoFleet(v, n)] if joint else [MujocoFleet(v, 1) for _ in range(n)]
    for fl in fleets:
        x = np.zeros((fl.n, 12))
        x[:, 6] = 4.0 * v.p.l * np.arange(fl.n)
        x[:, 10] = 2.0
        fl.set_state(x)
        fl.set_rotors(np.full((fl.n, 4), v.p.omega_hover ** 2), np.zeros(fl.n))
        fl.step(1)                     # warm-up: loads the compiled passive forces
    return fleets


def vehicle_steps_per_s(v, n: int, joint: bool, steps: int, repeat: int) -> float:
    fleets = hover_fleets(v, n, joint)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(steps):
            for fl in fleets:
                fl.step(1)
        best = min(best, time.perf_counter() - t0)
    return n * steps / best


def formation_rtf(plant: str, repeat: int) -> tuple[float, float]:
    """(best wall-clock real-time factor of the x case's loop, best CPU-time one: flight s / CPU s of the
    whole ``run_formation`` call), best of ``repeat``: on a loaded machine the second is the fair one."""
    from tsquad_formation.experiment import run_formation
    best, best_cpu = 0.0, 0.0
    with tempfile.TemporaryDirectory() as out:
        for _ in range(repeat):
            c0 = time.process_time()
            m = run_formation("x", "original", out, progress=False, plots=False, csv=False, plant=plant)
            best_cpu = max(best_cpu, m["duration_s"] / (time.process_time() - c0))
            best = max(best, m["real_time_factor"])
    return best, best_cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", type=int, default=200, help="physics steps per measurement (N = 1000: a tenth)")
    args = ap.parse_args()
    v = load_vehicle()
    rates = {"one_model": {}, "model_per_vehicle": {}}
    for n in (1, 10, 100, 1000):
        steps = max(5, args.steps // (10 if n >= 1000 else 1))
        for key, joint in (("one_model", True), ("model_per_vehicle", False)):
            r = vehicle_steps_per_s(v, n, joint, steps, args.repeat if n < 1000 else 1)
            rates[key][str(n)] = round(r)
            print(f"N = {n}, {key}: {r:,.0f} vehicle-steps/s", flush=True)
    best = {n: max(rates["one_model"][n], rates["model_per_vehicle"][n]) for n in rates["one_model"]}
    rtf, cpu = {}, {}
    for p in ("mujoco", "nonlinear"):
        wall, c = formation_rtf(p, args.repeat)
        rtf[p], cpu[p] = round(wall, 2), round(c, 2)
        print(f"thesis x formation on {p}: real-time factor {wall:.2f} (wall), {c:.2f} (CPU time)", flush=True)
    emit("mujoco", {"vehicle_steps_per_s": rates, "best_vehicle_steps_per_s": best,
                    "formation_x_real_time_factor": rtf, "formation_x_cpu_real_time_factor": cpu})


if __name__ == "__main__":
    main()
