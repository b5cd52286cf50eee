"""rcl_interfaces' parameter descriptor in full (ranges, constraints) and SetParametersResult,
for node code that runs on both runtimes.

    self.declare_parameter("radius_m", 1.5, rt.ParameterDescriptor(
        description="formation radius", floating_point_range=[rt.FloatingPointRange(0.2, 10.0)]))
    self.add_on_set_parameters_callback(lambda ps: rt.SetParametersResult(successful=True))

Under rclpy these become rcl_interfaces messages (``rclpy_backend``); on the standalone runtime
the node checks them as rclpy does (``check_descriptor``) and the parameter services send them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import params as P

#: rclpy.node.Node.PARAM_REL_TOL
PARAM_REL_TOL = 1e-6


@dataclass
class FloatingPointRange:
    from_value: float = 0.0
    to_value: float = 0.0
    step: float = 0.0


@dataclass
class IntegerRange:
    from_value: int = 0
    to_value: int = 0
    step: int = 0


@dataclass
class ParameterDescriptor(P.ParameterDescriptor):
    """rcl_interfaces/msg/ParameterDescriptor (``floating_point_range`` / ``integer_range``: a
    list of at most one range, as in the message)."""
    additional_constraints: str = ""
    floating_point_range: list = field(default_factory=list)
    integer_range: list = field(default_factory=list)


@dataclass
class SetParametersResult:
    """rcl_interfaces/msg/SetParametersResult."""
    successful: bool = False
    reason: str = ""


def full_descriptor(desc) -> ParameterDescriptor:
    """Any descriptor (tsquad's short one included) as the full one."""
    if isinstance(desc, ParameterDescriptor):
        return desc
    return ParameterDescriptor(name=desc.name, type=desc.type, description=desc.description,
                               read_only=desc.read_only, dynamic_typing=desc.dynamic_typing)


def check_range(name: str, value, desc) -> str | None:
    """rclpy's ``_apply_integer_range`` / ``_apply_floating_point_range``: None if ``value``
    satisfies the descriptor's range, else the reason (rclpy's wording)."""
    fr = getattr(desc, "floating_point_range", None) or []
    ir = getattr(desc, "integer_range", None) or []
    if fr and isinstance(value, (int, float)) and not isinstance(value, bool):
        r = fr[0]
        lo, hi = min(r.from_value, r.to_value), max(r.from_value, r.to_value)
        if math.isclose(value, lo, rel_tol=PARAM_REL_TOL) or math.isclose(value, hi, rel_tol=PARAM_REL_TOL):
            return None
        if not lo < value < hi:
            return f"Parameter {name} out of range Min: {lo}, Max: {hi}, value: {value}"
        if r.step != 0.0:
            k = round((value - lo) / r.step)
            if not math.isclose(lo + k * r.step, value, rel_tol=PARAM_REL_TOL):
                return (f"The parameter value for {name} is not close enough to a valid step. "
                        f"Min: {lo}, max: {hi}, value: {value}, step: {r.step}")
    if ir and isinstance(value, int) and not isinstance(value, bool):
        r = ir[0]
        lo, hi = min(r.from_value, r.to_value), max(r.from_value, r.to_value)
        if value in (lo, hi):
            return None
        if not lo < value < hi:
            return f"Parameter {name} out of range. Min: {lo}, Max: {hi}, value: {value}"
        if r.step != 0 and (value - lo) % r.step != 0:
            return (f"The parameter value for {name} is not a valid step. "
                    f"Min: {lo}, max: {hi}, value: {value}, step: {r.step}")
    return None
