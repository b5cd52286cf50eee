"""Quadrotor parameters (thesis Table 3.4 plus the values docs/readings.md §2 supplies)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace

from tsquad_msgs_py.param_spec import ParamSpec
from tsquad_msgs_py.param_table import declare_table
from tsquad_msgs_py.params_file import Fields, load_fields

__all__ = [
    "QuadParams", "PARAM_KEYS", "params_from_fields", "load_quad_params", "declare_quad_params", "QUAD_PARAMS"
]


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


#: the quadrotor's parameters, listed once: config key, ``QuadParams`` field, unit, what it is, range
#: (a closed range, as ROS 2 parameter ranges are: a physical quadrotor lies well inside it)
_ROWS = (
    ("quad.mass_kg", "m", "kg", "mass m (Table 3.4)", (1e-3, 1e3)),
    ("quad.arm_length_m", "l", "m", "arm length l, centre to rotor (Table 3.4)", (1e-3, 10.0)),
    ("quad.Ix_kgm2", "Ix", "kg m²", "moment of inertia I_x about the body x axis (Table 3.4)", (1e-9, 1e3)),
    ("quad.Iy_kgm2", "Iy", "kg m²", "moment of inertia I_y about the body y axis (Table 3.4)", (1e-9, 1e3)),
    ("quad.Iz_kgm2", "Iz", "kg m²", "moment of inertia I_z about the body z axis (Table 3.4)", (1e-9, 1e3)),
    ("quad.thrust_factor_b", "b", "N s²/rad²", "thrust factor b: a rotor's thrust b ω² (Table 3.4)", (1e-12, 1.0)),
    ("quad.drag_factor_d", "d", "N m s²/rad²", "drag factor d: a rotor's drag torque d ω² (Table 3.4)",
     (1e-12, 1.0)),
    ("quad.Kfax", "Kfax", "N m s²/rad²", "rotational drag coefficient about x (eq. 3.2)", (0.0, 1.0)),
    ("quad.Kfay", "Kfay", "N m s²/rad²", "rotational drag coefficient about y (eq. 3.2)", (0.0, 1.0)),
    ("quad.Kfaz", "Kfaz", "N m s²/rad²", "rotational drag coefficient about z (eq. 3.2)", (0.0, 1.0)),
    ("quad.Kftx", "Kftx", "N s/m", "translational drag coefficient along x (eq. 3.2)", (0.0, 10.0)),
    ("quad.Kfty", "Kfty", "N s/m", "translational drag coefficient along y (eq. 3.2)", (0.0, 10.0)),
    ("quad.Kftz", "Kftz", "N s/m", "translational drag coefficient along z (eq. 3.2)", (0.0, 10.0)),
    ("quad.Jr_kgm2", "Jr", "kg m²", "rotor inertia J_r (gyroscopic terms of eq. 3.2)", (0.0, 1.0)),
    ("quad.omega_max_rad_s", "omega_max", "rad/s", "rotor speed limit (saturation); above the hover speed",
     (1.0, 1e5)),
    ("quad.g_m_s2", "g", "m/s²", "gravitational acceleration g", (0.1, 100.0)),
)
#: config key -> dataclass field
PARAM_KEYS = {key: attr for key, attr, *_ in _ROWS}
_MAY_BE_ZERO = {"Kfax", "Kfay", "Kfaz", "Kftx", "Kfty", "Kftz", "Jr"}
#: the ``quad.*`` parameters of dynamics_node and controller_node (defaults: ``QuadParams()``)
QUAD_PARAMS = tuple(ParamSpec(key, float(getattr(QuadParams(), attr)), text, unit=unit, range=rng)
                    for key, attr, unit, text, rng in _ROWS)
_SPEC = {s.name: s for s in QUAD_PARAMS}


def params_from_fields(f: Fields) -> QuadParams:
    """Validate the ``quad.*`` keys of ``f``; every key is required."""
    values = {}
    for key, name in PARAM_KEYS.items():
        if name in _MAY_BE_ZERO:
            values[name] = f.float(key, nonnegative=True)
        else:
            values[name] = f.float(key, positive=True)
        why = _SPEC[key].problem(values[name])
        if why is not None:
            raise f.error(key, why)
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
    """Declare ``QUAD_PARAMS`` on a node (``param_table.declare_table``) and validate them as a file.

    ``node`` is anything with rclpy's ``declare_parameter(name, value, descriptor)``; values
    normally come from ``--params-file config/quadrotor.yaml``. A bad one raises ConfigError
    naming the parameter and the node."""
    values = declare_table(node, QUAD_PARAMS)
    return params_from_fields(Fields(values, f"parameters of {node.get_fully_qualified_name()}"))
