"""Delay margin of the formation law, offline (the offline half of bench/network.py; docs/delay.md).

Sweeps the one-way delay 0…600 ms (25 ms steps, jitter ±20 ms, 10 % loss per message and link,
at the graph's message rates) over the thesis cases x, xy, xyz with the law as printed and with
``predict``, and prints per-mode margins and radial RMS lines, then one JSON object on the last line:
``{"delay_margin_ms": {"none": …, "predict": …}, "radial_rms_cm": {"nominal": …, "delay150_loss10": …,
"delay150_loss10_none": …}, "wall_s": …}`` (radial RMS: worst of the three cases; 150 ms with predict
unless labelled none). Not a timing benchmark: the numbers are physics, the wall time is for scale.
The object is also appended to bench/results/delay_margin.jsonl (bench/results.py).
Usage: python bench/delay_margin.py [--ops original]
"""
from __future__ import annotations

import argparse
import time

from results import emit  # bench/ is on sys.path: this file is run as a script

from tsquad_formation.delay_sweep import delay_margin_summary


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ops", default="original")
    args = ap.parse_args()
    t0 = time.perf_counter()
    s = delay_margin_summary(ops=args.ops)
    wall = time.perf_counter() - t0
    for mode, ms in s["delay_margin_ms"].items():
        print(f"delay margin, {mode}: {ms} ms", flush=True)
    for k, v in s["radial_rms_cm"].items():
        print(f"radial RMS {k}: {v} cm", flush=True)
    emit("delay_margin", {**s, "wall_s": round(wall, 1)})


if __name__ == "__main__":
    main()
