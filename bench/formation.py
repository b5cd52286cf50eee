"""Formation benchmark: real-time factor of the offline fleet simulation (1 kHz physics).

- each thesis case (leader + 3 followers, the case's full length, original operating points);
- N = 10, 100, 1000 followers (random starts in the leader's plane, leader hovering then
  flying the x case's waypoints; R chosen so the adjacent spacing d stays 2.598 m as in
  the thesis; 10 s of flight), wall time of the simulation loop only (recording included,
  plots and CSV excluded).
Prints one line per run, then one JSON object on the last line (also appended to
bench/results/formation.jsonl).
Usage: python bench/formation.py [--repeat K]   (best of K, default 3)
"""
from __future__ import annotations

import argparse
import dataclasses
import math

from results import emit  # bench/ is on sys.path: this file is run as a script

from tsquad_controller.closed_loop import make_closed_loop
from tsquad_formation.fleet_sim import simulate
from tsquad_formation.scenario import THESIS_CASES, load_scenario, with_overrides


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--large-duration", type=float, default=10.0)
    args = ap.parse_args()
    cl = make_closed_loop("original")
    simulate(dataclasses.replace(load_scenario("x"), duration=0.1), "original", closed_loop=cl)  # JIT warm-up
    rtf = {}
    for case in THESIS_CASES:
        sc = load_scenario(case)
        best = max(simulate(sc, "original", closed_loop=cl).real_time_factor for _ in range(args.repeat))
        rtf[case] = round(best, 1)
        print(f"{case}: {sc.duration:.0f} s flight, N = {sc.n_vehicles}, real-time factor {best:.1f}", flush=True)
    big = {}
    for n in (10, 100, 1000):
        base = load_scenario("x")
        radius = 2.598076211353316 / (2.0 * math.sin(math.pi / n))
        sc = dataclasses.replace(with_overrides(base, followers=n, radius=radius), duration=args.large_duration)
        reps = args.repeat if n < 1000 else max(1, args.repeat - 1)
        best = max(simulate(sc, "original", closed_loop=cl).real_time_factor for _ in range(reps))
        big[str(n)] = round(best, 2)
        print(f"{n} followers (R = {radius:.1f} m): real-time factor {best:.2f}", flush=True)
    emit("formation", {"real_time_factor": rtf, "followers_real_time_factor": big})


if __name__ == "__main__":
    main()
