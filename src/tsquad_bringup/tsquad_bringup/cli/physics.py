"""``tsquad physics``: regenerate docs/physics.md — eq. 3.2 against MuJoCo, open and closed loop (issue 32).

Open loop: ``tsquad_dynamics.physics_check.cross_check`` (per-state NRMSE, traced term by term).
Closed loop: the chapter 3–4 experiments (step, sine, both operating-point sets) and the chapter 5
cases (x, xy, xyz, sine, both sets) on the nonlinear plant and on MuJoCo, side by side, and the
vehicles' steps. Writes ``--doc`` (default OUT/physics.md) and OUT/physics.json.
"""
from __future__ import annotations

import sys
from pathlib import Path

INTRO = """# Physics: eq. 3.2 against a rigid body on MuJoCo

Every flight before issue 32 was the controller against eq. 3.2, the equations its gains were designed
from. `--plant mujoco` flies the same vehicle as a rigid body in MuJoCo, whose model (MJCF) tsquad
generates from the vehicle's params file at start (`tsquad_dynamics.mjcf`): a free body of mass m and
inertia diag(Ix, Iy, Iz), four rotors as thrust sites in eq. 3.3's "+" layout with control ω_i² limited
to [0, ω_max²] and gear (0, 0, b, 0, 0, ±l·d) (the project reads ψ̈ = (l/Iz) u4, docs/readings.md §2),
four landing-gear feet and a ground plane at the gear height (so a vehicle standing on the ground has
z = 0 on every plant). What a rigid body lacks is applied per step as generalised forces
(`tsquad_dynamics.mujoco_plant.passive_forces`): the translational drag −Kft ⊙ v (world frame), the
rotational drag −Kfa ⊙ ω|ω| on the body rates and the rotors' gyroscopic torque Jr Ω_r (−q, p, 0).
MuJoCo integrates with its default semi-implicit Euler at the same 1 ms step, the input held over each
step (RK4, eq. 3.2's integrator, is `MujocoFleet(..., integrator="RK4")`: 3.8x the CPU per step for the
4-vehicle fleet; the open-loop tables below give its share, row *full, RK4*).

**The ground.** MuJoCo's contact holds the landing gear on the plane. The nonlinear and T-S plants get a
ground constraint when a flight asks for it (`ClosedLoop(ground=True)`, `HeldInputPlant(ground=True)`,
`--starts ground`): a step that ends below z = 0 is put back at z = 0 with every rate and velocity
zeroed (`model.ground_contact`); off, and a no-op above z = 0, in every air-start flight.
`--starts ground` (scenario key `starts: ground`) starts every vehicle on the ground below its start,
climbs on a minimum-jerk profile (`takeoff.climb_rate_m_s`, 0.5; `takeoff.height_m`, the scenario's
altitude), flies the scenario (its hover is the form-up), descends on a quintic that meets z = 0 at
`landing.touchdown_speed_m_s` (0.1) and idles each vehicle's motors once it is within 5 mm of the ground.

**Vehicles** (`--vehicle NAME|PATH`, `config/vehicles/`): *thesis* (Table 3.4, `config/quadrotor.yaml`,
the default), *crazyflie* (Förster 2015, the numbers Crazyswarm2's simulator uses) and *iris* (a 1.5 kg
X frame, PX4's SITL model), each file citing its numbers. The T-S models and LQR gains are derived from
the vehicle's own parameters on the same operating points; Q is kept (metres and radians mean the same
on any vehicle) and R is multiplied by (m_thesis / m)², so an input a given fraction of the hover
thrust costs the same (`tsquad_controller.vehicle_gains`). A vehicle file may scale the default step
(`vehicle.step_scale`) and set its formation radius (`vehicle.formation_radius_m`).

Regenerate this page with `./run.sh physics --doc docs/physics.md --out out/physics`.

## Where the two models differ, by construction
- **Kinematics.** Eq. 3.2 writes the rotational dynamics in the Euler rates (φ̇, θ̇, ψ̇) as if they
  were the body rates (p, q, r). A rigid body turns with its body rates, and the Euler angles follow by
  φ̇ = p + tθ (sφ q + cφ r), θ̇ = cφ q − sφ r, ψ̇ = (sφ q + cφ r)/cθ. The two agree to first order at
  level attitude only.
- **Gyroscopic term.** Eq. 3.2: −(Jr/Ix) Ω_r θ̇ and +(Jr/Iy) Ω_r φ̇; MuJoCo: the same with q, p.
- **Drag.** Eq. 3.2's rotational drag acts on the Euler rates, MuJoCo's on the body rates; the
  translational drag is the same world-frame −Kft ⊙ v on both.
"""

TRACE = """
How to read it: *full* is both models as flown; *no gyro* and *no rot. drag* switch that term off on
both sides; *neither* switches both off, leaving only the kinematics; *body rates* compares eq. 3.2's
(φ̇, θ̇, ψ̇) with MuJoCo's body rates (p, q, r) instead of its Euler rates.
"""


def _cell(v, fmt: str) -> str:
    if isinstance(v, bool) or v is None:
        return "" if v is None else str(v)
    if isinstance(v, float):
        return fmt.format(v)
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(f"{float(e):g}" for e in v) + ")"
    return str(v)


def _table(rows: list[dict], cols: list[str], fmt: str = "{:.2e}") -> str:
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    body = ["| " + " | ".join(_cell(r.get(c), fmt) for c in cols) + " |" for r in rows]
    return head + "\n".join(body) + "\n"


def open_loop_section(check: dict) -> str:
    from tsquad_dynamics.model import STATE_NAMES
    parts = ["\n## Open loop, 1 s, the same rotor speeds (NRMSE per state, `validate.nrmse`)\n", TRACE]
    titles = {"hover": "(a) from hover with §3.5's PRBS ω = ω_eq(1 ± 0.005)",
              "tilted": "(b) from φ = θ = 30° with φ̇ = θ̇ = ψ̇ = 2 rad/s, hover rotor speeds"}
    for case, variants in check.items():
        rows = [{"variant": name, **vals} for name, vals in variants.items()]
        parts += [f"\n### {titles[case]}\n\n", _table(rows, ["variant", *STATE_NAMES])]
    return "".join(parts)


def closed_loop_rows(out: Path) -> list[dict]:
    from tsquad_controller.experiments import sine_experiment, step_experiment
    rows = []
    for ops in ("original", "uniform"):
        for plant in ("nonlinear", "mujoco"):
            for name, fn in (("step", step_experiment), ("sine", sine_experiment)):
                print(f"physics: {name} {ops} {plant}", file=sys.stderr)
                rows.append(fn(ops, plant, out / f"{name}_{ops}_{plant}"))
    return rows


def vehicle_rows(out: Path) -> list[dict]:
    from tsquad_controller.experiments import step_experiment
    from tsquad_dynamics.vehicles import vehicle_names
    rows = []
    for v in vehicle_names():
        for plant in ("nonlinear", "mujoco"):
            print(f"physics: step {v} {plant}", file=sys.stderr)
            rows.append(step_experiment("original", plant, out / f"step_{v}_{plant}", vehicle=v))
    return rows


def formation_rows(out: Path, cases, vehicles=(None,), ops_sets=("original", "uniform"), starts="auto") -> list[dict]:
    from tsquad_formation.experiment import run_formation
    rows = []
    for case in cases:
        for vehicle in vehicles:
            for ops in ops_sets:
                for plant in ("nonlinear", "mujoco"):
                    tag = "_".join(str(w) for w in (case, vehicle or "thesis", ops, plant, starts))
                    print(f"physics: formation {tag}", file=sys.stderr)
                    m = run_formation(case, ops, out / f"formation_{tag}", progress=False, plots=False, csv=False,
                                      plant=plant, vehicle=vehicle, starts=starts)
                    rows.append({"plant": plant, "vehicle": vehicle or "thesis", **m})
    return rows


def run_physics(out: Path, doc: Path, formation_cases=("x", "xy", "xyz", "sine")) -> dict:
    from tsquad_controller.experiment_config import load_experiment_config
    from tsquad_controller.results import write_json
    from tsquad_dynamics.physics_check import cross_check
    from tsquad_dynamics.vehicles import load_vehicle

    out.mkdir(parents=True, exist_ok=True)
    check = cross_check(load_vehicle(), load_experiment_config().validate)
    single = closed_loop_rows(out)
    vehicles = vehicle_rows(out)
    formation = formation_rows(out, formation_cases) if formation_cases else []
    from tsquad_dynamics.vehicles import vehicle_names
    fleets = formation_rows(out, ("x",), vehicle_names(), ("original",)) if formation_cases else []
    ground = formation_rows(out, ("x",), (None,), ("original",), "ground") if formation_cases else []
    md = [INTRO, open_loop_section(check),
          "\n## Closed loop: chapters 3–4 (PDC–LQR, the thesis vehicle)\n\n",
          _table(single, ["experiment", "ops", "plant", "settling_time_s", "overshoot_pct", "max_tilt_deg",
                          "final_position_error_m", "tracking_rms_m", "ripple"], "{:.4g}"),
          "\nTarget: the step settles in < 5 s on every plant.\n",
          "\n## Vehicles: the step (default target × the vehicle's `step_scale`), original set\n\n",
          _table(vehicles, ["vehicle", "plant", "target_m", "settling_time_s", "overshoot_pct", "max_tilt_deg"],
                 "{:.4g}")]
    if formation:
        md += ["\n## Closed loop: chapter 5 formation (x, xy, xyz, sine)\n\n",
               _table(formation, ["scenario", "ops", "plant", "radial_error_rms_m", "spacing_error_rms_m",
                                  "min_separation_m", "separation_floor_m", "leader_tracking_rms_m", "settle_time_s"],
                      "{:.5g}"),
               "\nTargets: radial and spacing RMS < 5 cm; min separation ≥ 0.5·min(R, d) (`separation_floor_m`). "
               "The formation flights tilt little, where the two models agree to a few parts in 10⁵; the "
               "real-time factors are `bench/mujoco.py`'s.\n",
               "\n## Vehicles: the x formation (original set; R from the vehicle file)\n\n",
               _table(fleets, ["vehicle", "plant", "radius_m", "radial_error_rms_m", "spacing_error_rms_m",
                               "min_separation_m", "separation_floor_m"], "{:.5g}"),
               "\n## From the ground to the ground: the x case with `--starts ground`\n\n",
               _table(ground, ["plant", "takeoff_s", "climb_time_s", "radial_error_rms_m", "spacing_error_rms_m",
                               "min_separation_m", "landed", "touchdown_speed_max_m_s", "bounce_max_m"], "{:.4g}"),
               "\nTargets: touch-down vertical speed < 0.3 m/s, no bounce over 5 cm, motors idle after touch-down "
               "(`landed`: every vehicle touched down and idles).\n"]
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text("".join(md))
    result = {"open_loop": check, "single_vehicle": single, "vehicles": vehicles, "formation": formation,
              "vehicle_formation": fleets, "ground": ground}
    write_json(out / "physics.json", result)
    return result


def register(sub) -> None:
    p = sub.add_parser("physics", help="eq. 3.2 against MuJoCo: open-loop cross-check and closed-loop tables",
                       description="Regenerate docs/physics.md: the open-loop cross-check of eq. 3.2 against "
                       "the MuJoCo rigid body and the chapter 3-5 experiments on both plants.")
    p.add_argument("--out", required=True, help="output folder (every run's plots and metrics, physics.json)")
    p.add_argument("--doc", default=None, help="the page to write (default OUT/physics.md)")
    p.add_argument("--no-formation", action="store_true", help="skip the chapter 5 flights")

    def run(args) -> int:
        out = Path(args.out)
        doc = Path(args.doc) if args.doc else out / "physics.md"
        run_physics(out, doc, () if args.no_formation else ("x", "xy", "xyz", "sine"))
        print(f"wrote {doc} and {out}/physics.json", file=sys.stderr)
        return 0

    p.set_defaults(func=run)
