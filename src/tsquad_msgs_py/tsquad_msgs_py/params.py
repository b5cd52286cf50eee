"""Parameters with rclpy's semantics: typed on declaration, overridden by params files and ``-p``.

Params files use the ROS 2 format::

    /**:                      # every node
      ros__parameters: {use_sim_time: false}
    /quad1/dynamics:          # one node by fully qualified name (also "dynamics", "/*/dynamics")
      ros__parameters:
        rate_hz: 1000.0
        gains: {kp: 2.0}      # nested keys become "gains.kp"

Sources apply in command-line order (later wins).  One deliberate difference
from rclpy: an integer value is accepted for a double parameter (``-p rate:=1000``).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from .params_file import ConfigError, load_sections, node_matches, node_parameters  # noqa: F401 (re-exported)


class ParameterError(ConfigError):
    """A parameter declaration or override is wrong (a ConfigError: exit code 2 in a node)."""

    def __init__(self, message: str):
        ValueError.__init__(self, message)
        self.path, self.field = None, None


class ParameterTypeError(ParameterError, TypeError):
    pass


class ParameterNotDeclaredError(ParameterError, LookupError):
    pass


class ParameterAlreadyDeclaredError(ParameterError):
    pass


class ParameterType(enum.IntEnum):
    """Values of rcl_interfaces/msg/ParameterType."""
    NOT_SET = 0
    BOOL = 1
    INTEGER = 2
    DOUBLE = 3
    STRING = 4
    BYTE_ARRAY = 5
    BOOL_ARRAY = 6
    INTEGER_ARRAY = 7
    DOUBLE_ARRAY = 8
    STRING_ARRAY = 9


_TYPE_WORD = {
    ParameterType.NOT_SET: "not set", ParameterType.BOOL: "bool", ParameterType.INTEGER: "integer",
    ParameterType.DOUBLE: "double", ParameterType.STRING: "string", ParameterType.BYTE_ARRAY: "byte array",
    ParameterType.BOOL_ARRAY: "bool array", ParameterType.INTEGER_ARRAY: "integer array",
    ParameterType.DOUBLE_ARRAY: "double array", ParameterType.STRING_ARRAY: "string array",
}


def type_of(value) -> ParameterType:
    if value is None:
        return ParameterType.NOT_SET
    if isinstance(value, bool):
        return ParameterType.BOOL
    if isinstance(value, int):
        return ParameterType.INTEGER
    if isinstance(value, float):
        return ParameterType.DOUBLE
    if isinstance(value, str):
        return ParameterType.STRING
    if isinstance(value, (bytes, bytearray)):
        return ParameterType.BYTE_ARRAY
    if hasattr(value, "tolist") and not isinstance(value, (list, tuple)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        if all(isinstance(v, bool) for v in value) and value:
            return ParameterType.BOOL_ARRAY
        if all(isinstance(v, int) and not isinstance(v, bool) for v in value) and value:
            return ParameterType.INTEGER_ARRAY
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value) and value:
            return ParameterType.DOUBLE_ARRAY
        if all(isinstance(v, str) for v in value) and value:
            return ParameterType.STRING_ARRAY
        if not value:
            return ParameterType.NOT_SET  # empty list: type decided by the declaration
    raise ParameterTypeError(f"unsupported parameter value {value!r} ({type(value).__name__})")


def coerce(name: str, declared: ParameterType, value, origin: str = ""):
    """Check ``value`` against the declared type; returns the (possibly promoted) value."""
    where = f" (from {origin})" if origin else ""
    got = type_of(value)
    if hasattr(value, "tolist") and not isinstance(value, (list, tuple)):
        value = value.tolist()
    if declared == ParameterType.NOT_SET or got == declared:
        return list(value) if isinstance(value, tuple) else value
    if got == ParameterType.NOT_SET and declared in (
            ParameterType.BOOL_ARRAY, ParameterType.INTEGER_ARRAY, ParameterType.DOUBLE_ARRAY,
            ParameterType.STRING_ARRAY) and isinstance(value, (list, tuple)):
        return []
    if declared == ParameterType.DOUBLE and got == ParameterType.INTEGER:
        return float(value)
    if declared == ParameterType.DOUBLE_ARRAY and got == ParameterType.INTEGER_ARRAY:
        return [float(v) for v in value]
    raise ParameterTypeError(
        f"parameter '{name}' expects type {_TYPE_WORD[declared]}, got {_TYPE_WORD[got]} value {value!r}{where}")


class Parameter:
    """``rclpy.parameter.Parameter`` look-alike: ``.name``, ``.value``, ``.type_``."""
    Type = ParameterType

    def __init__(self, name: str, type_: ParameterType | None = None, value=None):
        self.name = name
        if type_ is None:
            type_ = type_of(value)
        self.type_ = ParameterType(type_)
        self.value = coerce(name, self.type_, value) if value is not None else None

    def __repr__(self):
        return f"Parameter({self.name!r}, {self.type_.name}, {self.value!r})"


@dataclass
class ParameterDescriptor:
    """Subset of rcl_interfaces/msg/ParameterDescriptor."""
    name: str = ""
    type: int = 0
    description: str = ""
    read_only: bool = False
    dynamic_typing: bool = False


# --- params files: tsquad_msgs_py.params_file is the one reader (same matching offline) -------

def load_params_file(path: str) -> list[tuple[str, dict]]:
    """[(node pattern, {param: value})] in file order (``params_file.load_sections``)."""
    return load_sections(path)


def overrides_for(fqn: str, node_name: str, sources) -> dict:
    """{param: (value, origin)} for a node, applying ROS args sources in order."""
    out: dict = {}
    for src in sources:
        if src[0] == "file":
            # what the file's matching sections give the node, in file order (a copy of those
            # only: a composed process's params file has a section for every node of the fleet)
            for k, v in node_parameters([src[1]], fqn).items():
                out[k] = (v, f"params file {src[1]}")
        else:
            _, node, name, value = src
            if node is None or node in (node_name, fqn, fqn.lstrip("/")):
                out[name] = (value, "command line -p")
    return out
