"""Settings of the single-vehicle experiments, from ``config/experiments.yaml``."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

from tsquad_dynamics.validate import ValidateConfig
from tsquad_msgs_py.params_file import load_fields

from .references import SineReference, StepReference

__all__ = [
    "RunConfig", "ExperimentConfig", "load_experiment_config", "FormationDefaults",
    "formation_defaults_from_fields", "load_formation_defaults"
]


@dataclass(frozen=True)
class RunConfig:
    reference: object
    duration_s: float
    dt_s: float
    transient_s: float = 0.0


@dataclass(frozen=True)
class FormationDefaults:
    """``formation.*``: what ``tsquad formation`` flies when neither its command line (``--controller``,
    ``--law``, ``--spacing-spring``, ``--delay-compensation``) nor the scenario file (``law``,
    ``k_spacing``) says (issue 34; docs/formation.md "Anchored law" has the measurements behind them).
    ``tsquad compare`` does not read them: it flies the thesis's controller (``pdc``) and law (``thesis``).
    Missing keys: the thesis's choices."""

    controller: str = "pdc"
    law: str = "thesis"
    k_spacing: float = 0.0
    delay_compensation: str = "none"


@dataclass(frozen=True)
class ExperimentConfig:
    validate: ValidateConfig
    step: RunConfig
    sine: RunConfig
    formation: FormationDefaults = FormationDefaults()


def formation_defaults_from_fields(f) -> FormationDefaults:
    from .names import OFFLINE_CONTROLLERS
    return FormationDefaults(controller=f.str("formation.controller", "pdc", choices=OFFLINE_CONTROLLERS),
                             law=f.str("formation.law", "thesis", choices=("thesis", "anchored")),
                             k_spacing=f.float("formation.k_spacing", 0.0, nonnegative=True),
                             delay_compensation=f.str("formation.delay_compensation", "none",
                                                      choices=("none", "predict")))


def load_formation_defaults(path: str | os.PathLike = "experiments") -> FormationDefaults:
    """``formation.*`` of ``config/experiments.yaml``."""
    return formation_defaults_from_fields(load_fields(path))


def load_experiment_config(path: str | os.PathLike = "experiments") -> ExperimentConfig:
    """Read and validate ``config/experiments.yaml``; errors name the file and field."""
    f = load_fields(path)
    v = ValidateConfig(
        duration_s=f.float("validate.duration_s", positive=True),
        dt_s=f.float("validate.dt_s", positive=True),
        prbs_bit_s=f.float("validate.prbs_bit_s", positive=True),
        prbs_amplitude=f.float("validate.prbs_amplitude", positive=True, hi=0.5),
        seed=f.int("validate.seed", lo=0),
    )
    step = RunConfig(
        reference=StepReference(tuple(f.array("step.target_m", (3,))),
                                math.radians(f.float("step.yaw_deg"))),
        duration_s=f.float("step.duration_s", positive=True),
        dt_s=f.float("step.dt_s", positive=True),
    )
    sine = RunConfig(
        reference=SineReference(
            amplitude=tuple(f.array("sine.amplitude_m", (3,))),
            omega=tuple(f.array("sine.omega_rad_s", (3,), nonnegative=True)),
            phase=tuple(f.array("sine.phase_rad", (3,))),
            offset=tuple(f.array("sine.offset_m", (3,))),
            yaw=math.radians(f.float("sine.yaw_deg")),
        ),
        duration_s=f.float("sine.duration_s", positive=True),
        dt_s=f.float("sine.dt_s", positive=True),
        transient_s=f.float("sine.transient_s", nonnegative=True),
    )
    if sine.transient_s >= sine.duration_s:
        raise f.error("sine.transient_s", "must be shorter than sine.duration_s")
    formation = formation_defaults_from_fields(f)
    f.finish()
    return ExperimentConfig(validate=v, step=step, sine=sine, formation=formation)


