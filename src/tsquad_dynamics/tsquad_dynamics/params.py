"""Quadrotor parameters (thesis Table 3.4 plus the values docs/readings.md §2 supplies)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace

from tsquad_msgs_py.params_file import Fields, load_fields

__all__ = ["QuadParams", "PARAM_KEYS", "params_from_fields", "load_quad_params", "declare_quad_params"]


@dataclass(frozen=True)
class QuadParams:
    """Physical parameters, SI units. Names follow eq. 3.2-3.3."""

    m: float = 0.486
    l: float = 0.225  # noqa: E741 (the thesis's symbol for the arm length)
    Ix: float = 4.856e-3
    Iy: float = 4.856e-3
    Iz: float = 8.801e-3
    b: float = 2.923e-5
    d: float = 1.12e-6
    Kfax: float = 5.567e-4
    Kfay: float = 5.567e-4
    Kfaz: float = 6.354e-4
    Kftx: float = 5.567e-4
    Kfty: float = 5.567e-4
    Kftz: float = 6.354e-4
    Jr: float = 2.8385e-5
    omega_max: float = 404.0
    g: float = 9.81

    @property
    def omega_hover(self) -> float:
        """Hover rotor speed ω_eq = sqrt(m g / 4 b), rad/s (eq. 3.18)."""
        return math.sqrt(self.m * self.g / (4.0 * self.b))

    def scaled(self, mass: float = 1.0, inertia: float = 1.0) -> "QuadParams":
        """A copy with mass and inertias multiplied (parameter-uncertainty studies)."""
        return replace(self, m=self.m * mass, Ix=self.Ix * inertia, Iy=self.Iy * inertia,
                       Iz=self.Iz * inertia)

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(getattr(self, f.name) for f in fields(self))


#: config key -> dataclass field
PARAM_KEYS = {
    "quad.mass_kg": "m", "quad.arm_length_m": "l", "quad.Ix_kgm2": "Ix", "quad.Iy_kgm2": "Iy",
    "quad.Iz_kgm2": "Iz", "quad.thrust_factor_b": "b", "quad.drag_factor_d": "d",
    "quad.Kfax": "Kfax", "quad.Kfay": "Kfay", "quad.Kfaz": "Kfaz", "quad.Kftx": "Kftx",
    "quad.Kfty": "Kfty", "quad.Kftz": "Kftz", "quad.Jr_kgm2": "Jr",
    "quad.omega_max_rad_s": "omega_max", "quad.g_m_s2": "g",
}
_MAY_BE_ZERO = {"Kfax", "Kfay", "Kfaz", "Kftx", "Kfty", "Kftz", "Jr"}


def params_from_fields(f: Fields) -> QuadParams:
    """Validate the ``quad.*`` keys of ``f``; every key is required."""
    values = {}
    for key, name in PARAM_KEYS.items():
        if name in _MAY_BE_ZERO:
            values[name] = f.float(key, nonnegative=True)
        else:
            values[name] = f.float(key, positive=True)
    p = QuadParams(**values)
    if p.omega_max <= p.omega_hover:
        raise f.error("quad.omega_max_rad_s",
                      f"must exceed the hover speed {p.omega_hover:.1f} rad/s, got {p.omega_max}")
    return p


def load_quad_params(path: str | os.PathLike = "quadrotor") -> QuadParams:
    """Read ``config/quadrotor.yaml`` (or ``path``) into ``QuadParams``.

    Raises ``ConfigError`` naming the file and field for a missing key, a
    non-number, NaN/inf or a non-positive mass/inertia/length.
    """
    f = load_fields(path)
    p = params_from_fields(f)
    f.finish()
    return p


def declare_quad_params(node) -> QuadParams:
    """Declare the ``quad.*`` parameters on a node (defaults: ``QuadParams()``) and validate them.

    ``node`` is anything with rclpy's ``declare_parameter(name, value, descriptor)``; values
    normally come from ``--params-file config/quadrotor.yaml``. A bad one raises ConfigError
    naming the parameter and the node."""
    defaults = QuadParams()
    values = {key: node.declare_parameter(key, float(getattr(defaults, attr)),
                                          f"quadrotor parameter {attr} (SI)").value
              for key, attr in PARAM_KEYS.items()}
    return params_from_fields(Fields(values, f"parameters of {node.get_fully_qualified_name()}"))
