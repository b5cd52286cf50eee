"""Settings of the single-vehicle experiments, from ``config/experiments.yaml``."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

from tsquad_dynamics.validate import ValidateConfig
from tsquad_msgs_py.params_file import load_fields

from .references import SineReference, StepReference


@dataclass(frozen=True)
class RunConfig:
    reference: object
    duration_s: float
    dt_s: float
    transient_s: float = 0.0


@dataclass(frozen=True)
class OfflineDefaults:
    """``defaults.*``: what the offline commands fly when not told (``tsquad step|sine|formation``
    without ``--controller`` / ``--law`` / ``--spacing-spring`` / ``--delay-compensation``, issue 34; the
    formation keys only where the scenario file has no value of its own). ``tsquad compare`` does not
    read them: it picks the thesis's controller (``pdc``) and offset law (``thesis``) itself."""

    controller: str = "pdc"
    formation_law: str = "thesis"
    k_spacing: float = 0.0
    delay_compensation: str = "none"


@dataclass(frozen=True)
class ExperimentConfig:
    validate: ValidateConfig
    step: RunConfig
    sine: RunConfig
    defaults: OfflineDefaults = OfflineDefaults()


def offline_defaults_from_fields(f) -> OfflineDefaults:
    from .names import OFFLINE_CONTROLLERS
    return OfflineDefaults(controller=f.str("defaults.controller", "pdc", choices=OFFLINE_CONTROLLERS),
                           formation_law=f.str("defaults.formation_law", "thesis", choices=("thesis", "anchored")),
                           k_spacing=f.float("defaults.k_spacing", 0.0, nonnegative=True),
                           delay_compensation=f.str("defaults.delay_compensation", "none",
                                                    choices=("none", "predict")))


def load_offline_defaults(path: str | os.PathLike = "experiments") -> OfflineDefaults:
    """``defaults.*`` of ``config/experiments.yaml`` (missing keys: the thesis's choices)."""
    return offline_defaults_from_fields(load_fields(path))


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
    defaults = offline_defaults_from_fields(f)
    f.finish()
    return ExperimentConfig(validate=v, step=step, sine=sine, defaults=defaults)


