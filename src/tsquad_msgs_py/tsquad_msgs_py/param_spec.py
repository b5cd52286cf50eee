"""A node parameter described once (``ParamSpec``), and what follows from it with no ROS runtime.

One tuple of specs per node (``*_params.py`` beside the node, or beside the numerics a table
configures) drives: the declaration with a full rcl_interfaces descriptor (range, read-only,
``additional_constraints``; :mod:`tsquad_msgs_py.param_table`), the check of a value set in flight
(:meth:`ParamSpec.problem`, rclpy's wording for ranges), the node's section of
``docs/parameters.md`` (:func:`markdown_table`) and the check of the params files
(``param_table.check_params_file``).

    ParamSpec("radius_m", 1.5, "formation radius R", unit="m", range=(0.05, 100.0), dynamic=True)

``range`` is closed, as rcl_interfaces' ranges are (``(from, to)`` or ``(from, to, step)``); for
an array it bounds each entry (rcl_interfaces has no array ranges: the descriptor says it in
``additional_constraints``). ``choices`` are the strings a parameter may take. ``read_only``: the
runtime refuses any set (``Trying to set a read-only parameter``); otherwise ``dynamic`` says
whether a set in flight is taken, else it is refused as read at start-up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

from . import params as P
from .param_ext import FloatingPointRange, IntegerRange, ParameterDescriptor, check_range

_ARRAYS = (P.ParameterType.BOOL_ARRAY, P.ParameterType.INTEGER_ARRAY, P.ParameterType.DOUBLE_ARRAY,
           P.ParameterType.STRING_ARRAY)


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node. ``default``: its value (and so its type); with ``derived`` the node
    computes the default when it declares it (``derived`` says how, for the docs) and ``default``
    only gives the type."""

    name: str
    default: Any
    description: str
    unit: str = ""
    range: tuple | None = None
    choices: tuple | None = None
    length: int | None = None
    read_only: bool = False
    dynamic: bool = False
    derived: str = ""

    @cached_property
    def type(self) -> P.ParameterType:
        return P.type_of(self.default)

    @cached_property
    def descriptor(self) -> ParameterDescriptor:
        """rcl_interfaces/msg/ParameterDescriptor of the parameter (``param_ext``: both runtimes)."""
        d = ParameterDescriptor(name=self.name, type=int(self.type), read_only=self.read_only,
                                description=self.description + (f" [{self.unit}]" if self.unit else ""),
                                additional_constraints=self.constraints)
        if self.range is not None and self.type == P.ParameterType.DOUBLE:
            d.floating_point_range = [FloatingPointRange(*(float(v) for v in self.range))]
        elif self.range is not None and self.type == P.ParameterType.INTEGER:
            d.integer_range = [IntegerRange(*(int(v) for v in self.range))]
        return d

    @cached_property
    def constraints(self) -> str:
        """``additional_constraints``: what the ranges cannot say, and whether it may change in flight."""
        out = []
        if self.choices:
            out.append("one of: " + ", ".join(self.choices))
        if self.type in _ARRAYS and self.length:
            out.append(f"{self.length} entries")
        if self.type in _ARRAYS and self.range is not None:
            out.append(f"each in [{_num(self.range[0])}, {_num(self.range[1])}]")
        if not self.read_only:
            out.append("may change in flight" if self.dynamic else "read at start-up: cannot change in flight")
        return "; ".join(out)

    def problem(self, value) -> str | None:
        """Why ``value`` is not a value of this parameter (range in rclpy's wording, choices,
        entries), or None. The type is the runtime's to check."""
        if value is None:
            return None
        if self.type == P.ParameterType.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if self.range is not None and self.type in (P.ParameterType.DOUBLE, P.ParameterType.INTEGER):
            return check_range(self.name, value, self.descriptor)
        if self.choices is not None and value not in self.choices:
            return f"Parameter {self.name} must be one of: {', '.join(self.choices)}; value: {value!r}"
        if self.type in _ARRAYS:
            return self._array_problem(list(value))
        return None

    def _array_problem(self, values: list) -> str | None:
        if self.length is not None and len(values) != self.length:
            return f"Parameter {self.name} needs {self.length} entries, got {len(values)}: {values}"
        if self.range is not None:
            lo, hi = min(self.range[:2]), max(self.range[:2])
            for i, v in enumerate(values):
                if not (isinstance(v, (int, float)) and lo <= v <= hi):
                    return f"Parameter {self.name} entry {i} out of range Min: {lo}, Max: {hi}, value: {v}"
        return None

    def given(self, value) -> ParamSpec:
        """This spec with ``value`` as its default (a default the node computed)."""
        return replace(self, default=value, derived="")


def changed(table, **flags) -> tuple:
    """``table`` with the flags of some specs changed: ``changed(T, radius_m={"dynamic": True})``."""
    return tuple(replace(s, **flags[s.name]) if s.name in flags else s for s in table)


#: the SCHED_FIFO priority of a node's process (``nodekit.take_thread_priority``), in every node's table
THREAD_PRIORITY = ParamSpec(
    "thread_priority", 0, "SCHED_FIFO priority (1-99) of this node's process (the thread running its callbacks "
    "and the DDS threads), taken once its compiled code is loaded; 0: the default scheduler (docs/runtime.md, "
    "'Real-time priority')", range=(0, 99))


# --- docs/parameters.md ------------------------------------------------------------------------------------
def _num(v) -> str:
    if isinstance(v, float) and (math.isinf(v) or v != int(v) or abs(v) >= 1e6):
        return f"{v:g}"
    return str(int(v)) if isinstance(v, float) else str(v)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f"`{v!r}`" if v == "" else f"`{v}`"
    if isinstance(v, (list, tuple)):
        return "`[" + ", ".join(_value(x).strip("`") if not isinstance(x, str) else repr(x) for x in v) + "]`"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _limits(s: ParamSpec) -> str:
    if s.choices:
        return ", ".join(f"`{c}`" for c in s.choices)
    if s.range is None:
        return ""
    text = f"{_num(s.range[0])} … {_num(s.range[1])}"
    if len(s.range) > 2 and s.range[2]:
        text += f", step {_num(s.range[2])}"
    if s.type in _ARRAYS:
        text = "each " + text
    return text + (f"; {s.length} entries" if s.type in _ARRAYS and s.length else "")


def markdown_table(table) -> str:
    """One markdown table of ``table``'s parameters (docs/parameters.md), in declaration order."""
    lines = ["| parameter | type | default | unit | range / choices | read-only | in flight | description |",
             "|---|---|---|---|---|---|---|---|"]
    for s in table:
        default = s.derived if s.derived else _value(s.default)
        flight = "—" if s.read_only else ("yes" if s.dynamic else "no")
        desc = s.description.replace("|", "\\|")
        lines.append(f"| `{s.name}` | {P._TYPE_WORD[s.type]} | {default} | {s.unit} | {_limits(s)} | "
                     f"{'yes' if s.read_only else 'no'} | {flight} | {desc} |")
    return "\n".join(lines) + "\n"


# --- the same specs over a params file (the offline readers) -------------------------------------------------
def read_field(f, spec: ParamSpec, required: bool = False):
    """``spec``'s value from a ``params_file.Fields`` (its default when absent, unless ``required``),
    checked as a node checks it: ConfigError naming the file and the field. Arrays come as ndarrays."""
    default = None if required else spec.default
    if spec.type == P.ParameterType.DOUBLE_ARRAY:
        value = f.array(spec.name, (spec.length,) if spec.length else None, default)
        why = spec.problem(value.tolist())
    else:
        read = {P.ParameterType.DOUBLE: f.float, P.ParameterType.INTEGER: f.int, P.ParameterType.BOOL: f.bool,
                P.ParameterType.STRING: f.str}[spec.type]
        value = read(spec.name, default)
        why = spec.problem(value)
    if why is not None:
        raise f.error(spec.name, why)
    return value
