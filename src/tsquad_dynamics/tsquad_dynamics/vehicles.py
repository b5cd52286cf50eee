"""Vehicles: the thesis quadrotor (``config/quadrotor.yaml``, the default) and ``config/vehicles/*.yaml``.

A vehicle file is a ROS 2 params file read by the one reader (``tsquad_msgs_py.params_file``): the
``quad.*`` keys of ``config/quadrotor.yaml`` (``params.PARAM_KEYS``, validated by
``params.params_from_fields``: mass, inertias and arm > 0, rotor limit above the hover speed) and the
optional ``vehicle.*`` keys below, which only the MuJoCo model (``mjcf``), the experiments and the
LQR scaling read:

- ``vehicle.gear_height_m``: the centre of mass above the landing gear's contact points, m (default
  0.25 l); ``vehicle.foot_radius_m``: the radius of each of the four feet, m (default 0.05 l).
- ``vehicle.step_scale``: the default step target (``config/experiments.yaml``) is multiplied by it;
  ``vehicle.formation_radius_m``: the formation radius R of this vehicle's flights (default: the
  scenario's). Small vehicles fly proportionally smaller manoeuvres.
- ``vehicle.reference``: where the numbers come from (free text, kept in metrics).

Every error is a ``ConfigError`` naming the file and the field, raised before MuJoCo is touched.
No ROS import.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from tsquad_msgs_py.params_file import ConfigError, config_dir, load_fields, resolve

from .params import QuadParams, params_from_fields

__all__ = [
    "DEFAULT_VEHICLE", "Vehicle", "vehicle_names", "vehicle_path", "load_vehicle"
]

#: the default vehicle: thesis Table 3.4, the file every node reads
DEFAULT_VEHICLE = "thesis"
#: vehicle names that are not files in config/vehicles/
_BUILTIN = {"thesis": "quadrotor"}


@dataclass(frozen=True)
class Vehicle:
    """A vehicle: its eq. 3.2 parameters and what beyond them the MuJoCo model and the experiments use.

    gear_height : centre of mass above the feet's lowest points, m; foot_radius : m.
    step_scale : factor on the default step target; formation_radius : m or None (the scenario's).
    """

    name: str
    path: str
    p: QuadParams
    gear_height: float
    foot_radius: float
    step_scale: float = 1.0
    formation_radius: float | None = None
    reference: str = ""


def vehicle_names() -> tuple[str, ...]:
    """The vehicles by name: ``thesis`` and the files of ``config/vehicles``."""
    folder = config_dir() / "vehicles"
    files = sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []
    return tuple(dict.fromkeys([DEFAULT_VEHICLE, *files]))


def vehicle_path(name_or_path: str | os.PathLike | None) -> Path:
    """The params file of a vehicle name (``thesis``: ``config/quadrotor.yaml``) or a path."""
    name = str(name_or_path or DEFAULT_VEHICLE)
    if name in _BUILTIN:
        return resolve(_BUILTIN[name])
    return resolve(name, "vehicles")


def load_vehicle(name_or_path: str | os.PathLike | None = None) -> Vehicle:
    """Read and validate a vehicle (a name of ``vehicle_names()`` or a params file path).

    Raises ``ConfigError`` naming the file and field: a missing or non-positive mass, inertia or arm,
    a rotor limit at or below the hover speed (``params_from_fields``), a bad ``vehicle.*`` value or an
    unknown key.
    """
    path = vehicle_path(name_or_path)
    if not path.is_file():
        raise ConfigError(path, None, f"no such vehicle (known: {', '.join(vehicle_names())})")
    f = load_fields(path)
    p = params_from_fields(f)
    gear = f.float("vehicle.gear_height_m", 0.25 * p.l, positive=True)
    foot = f.float("vehicle.foot_radius_m", 0.05 * p.l, positive=True)
    if foot >= gear:
        raise f.error("vehicle.foot_radius_m", f"must be below vehicle.gear_height_m ({gear:g} m), got {foot:g}")
    scale = f.float("vehicle.step_scale", 1.0, positive=True)
    radius = f.float("vehicle.formation_radius_m", positive=True) if f.has("vehicle.formation_radius_m") else None
    ref = f.str("vehicle.reference", "")
    f.finish()
    name = str(name_or_path or DEFAULT_VEHICLE)
    return Vehicle(name=Path(name).stem if name.endswith((".yaml", ".yml")) else name, path=str(path), p=p,
                   gear_height=gear, foot_radius=foot, step_scale=scale,
                   formation_radius=radius, reference=ref)
