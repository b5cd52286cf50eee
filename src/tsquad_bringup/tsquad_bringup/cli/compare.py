"""``tsquad compare``: every experiment for both operating-point sets, side by side.

Runs step and sine on both plants with both sets (thesis section 4.4.4) and, when
the formation core is installed, the four chapter 5 cases with both sets; writes
``compare.md`` and ``compare.json`` (plus each run's own folder of plots and metrics).
It flies the thesis's controller (``pdc``, eq. 4.5) and offset law (``thesis``) whatever the
offline defaults (``config/experiments.yaml`` ``formation.*``) say.
"""
from __future__ import annotations

import sys
from pathlib import Path

from tsquad_controller.results import markdown_table, write_json
from tsquad_dynamics.plant import MODEL_PLANTS

OPS = ("original", "uniform")
SINGLE_COLUMNS = ("experiment", "ops", "plant", "settling_time_s", "overshoot_pct", "max_tilt_deg",
                  "final_position_error_m", "tracking_rms_m", "ripple", "ripple_settled",
                  "closed_loop_max_real_eig")
FORMATION_COLUMNS = ("scenario", "ops", "radial_error_rms_m", "spacing_error_rms_m", "min_separation_m",
                     "leader_tracking_rms_m", "settle_time_s", "ripple")


def run_compare(out: Path, formation: bool = True) -> dict:
    from tsquad_controller.experiments import sine_experiment, step_experiment, validate_experiment

    out.mkdir(parents=True, exist_ok=True)
    single = []
    validation = []
    for ops in OPS:
        m = validate_experiment(ops, out / f"validate_{ops}")
        validation.append({"ops": ops, "nrmse_max": m["nrmse_max"], **m["nrmse"]})
        for plant in MODEL_PLANTS:
            for name, fn in (("step", step_experiment), ("sine", sine_experiment)):
                print(f"compare: {name} {ops} {plant}", file=sys.stderr)
                single.append(fn(ops, plant, out / f"{name}_{ops}_{plant}", controller="pdc"))   # the thesis's
    result = {"single_vehicle": single, "validation": validation}
    md = ["# tsquad compare\n", "## Single vehicle (step and sine, thesis ch. 4)\n",
          markdown_table(single, SINGLE_COLUMNS), "\n## T-S model validation (NRMSE per state)\n",
          markdown_table(validation, ["ops", "nrmse_max", "phi", "theta", "psi", "x", "y", "z"])]
    if formation:
        try:
            from tsquad_formation.experiment import compare_formation
        except ImportError as exc:
            print(f"compare: formation table skipped ({exc})", file=sys.stderr)
        else:
            rows = compare_formation(out / "formation", controller="pdc", law="thesis")   # the thesis's
            result["formation"] = rows
            md += ["\n## Formation (thesis ch. 5, nonlinear plant)\n", markdown_table(rows, FORMATION_COLUMNS)]
    (out / "compare.md").write_text("".join(md))
    write_json(out / "compare.json", result)
    return result


def register(sub) -> None:
    p = sub.add_parser("compare", help="run every experiment for both operating-point sets; one table",
                       description="Step and sine on both plants and both sets, PRBS validation, and the "
                       "formation cases; writes OUT/compare.md and OUT/compare.json.")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--no-formation", action="store_true", help="skip the formation cases")

    def run(args) -> int:
        run_compare(Path(args.out), formation=not args.no_formation)   # errors: tsquad's main
        print((Path(args.out) / "compare.md").read_text())
        return 0

    p.set_defaults(func=run)
