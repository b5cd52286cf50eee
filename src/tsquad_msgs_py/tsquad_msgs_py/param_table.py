"""A node's parameter table at work: declared once, every set checked against it, the params files too.

    values = declare_table(node, DYNAMICS_PARAMS)                 # each with its full descriptor
    ...                                                            # (any further tables)
    watch_parameters(node, validate=reason_or_none, apply=apply)   # after the last declaration

:func:`declare_table` declares each :class:`~tsquad_msgs_py.param_spec.ParamSpec` with its
rcl_interfaces descriptor (range, read-only, constraints: what ``ros2 param describe`` prints, on
both runtimes) and returns the values in force; a value from a params file or ``-p`` that the
table refuses is a :class:`ConfigError` naming the file (or ``-p``) and the parameter.
:func:`watch_parameters` registers one on-set callback that refuses what the table forbids — a
parameter read at start-up (``dynamic=False``), a choice or array outside the table (ranges and
types the runtime checks itself, as rclpy) — then asks the node's ``validate``; the node's
``apply`` runs as a post-set callback, once the values are set (rclpy's
``add_post_set_parameters_callback``; the standalone runtime has the same). It also checks the
params files the node was given (:func:`check_node_params_files`).

:func:`check_params_file` checks a whole file against the tables of every node (the test of
``config/``). Duck-typed on rclpy's node API; no ROS import.
"""
from __future__ import annotations

import re
from dataclasses import replace

from .param_ext import SetParametersResult
from .params import ParameterTypeError, coerce, overrides_for
from .params_file import ConfigError, load_sections, node_matches


class _Table:
    """What a node declared from tables, and the overrides it was given ({name: (value, origin)})."""

    def __init__(self, node):
        self.specs: dict = {}
        sources = node.parameter_sources() if hasattr(node, "parameter_sources") else []
        self.sources = sources
        self.overrides = overrides_for(node.get_fully_qualified_name(), node.get_name(), sources) \
            if sources else {}


def _table(node) -> _Table:
    state = vars(node).get("_param_table")
    if state is None:
        state = vars(node)["_param_table"] = _Table(node)
    return state


def _fqn(node) -> str:
    """The node's name for messages (a stand-in node of a test may have none)."""
    return node.get_fully_qualified_name() if hasattr(node, "get_fully_qualified_name") else "the node"


def _origin_error(origin: str, name: str, problem: str, fqn: str) -> ConfigError:
    path = origin[len("params file "):] if origin.startswith("params file ") else origin
    return ConfigError(path, name, f"{problem} (a parameter of {fqn}; docs/parameters.md)")


def declare_table(node, table, values=None) -> dict:
    """Declare every spec of ``table`` on ``node`` and return {name: value in force}.

    ``values``: defaults the node computed, by name (required for a spec with ``derived``); a callable
    is given the values declared so far (``{"neighbours": lambda got: ...got["index"]...}``). Raises
    ConfigError naming the origin (params file, ``-p``) and the parameter for a value the spec
    refuses; the runtime raises its ParameterError (a ConfigError) for a wrong type. ``node`` needs only
    rclpy's ``declare_parameter`` (and ``parameter_sources`` for the origin of a value)."""
    state, fqn = _table(node), _fqn(node)
    values = values or {}
    out = {}
    for s in table:
        if s.derived and s.name not in values:
            raise TypeError(f"parameter {s.name} of {fqn}: its default is {s.derived}; pass it in values")
        default = values.get(s.name, s.default)
        if callable(default):
            default = default(out)
        given = state.overrides.get(s.name)
        if given is not None and s.problem(given[0]) is not None:
            raise _origin_error(given[1], s.name, s.problem(given[0]), fqn)
        got = node.declare_parameter(s.name, default, replace(s.descriptor)).value    # a node's own copy
        why = s.problem(got)
        if why is not None:
            raise _origin_error("ROS parameters", s.name, why, fqn)
        state.specs[s.name] = s
        out[s.name] = got
    return out


def refusal(specs: dict, params) -> str | None:
    """Why the table refuses setting ``params`` in flight (names the parameter), or None."""
    for p in params:
        s = specs.get(p.name)
        if s is None:
            continue                # the runtime's own (use_sim_time)
        why = s.problem(p.value)    # first, as the runtime checks a range before any callback
        if why is not None:
            return why
        if not s.dynamic:
            return (f"Parameter {p.name} cannot change in flight: the node reads it at start-up "
                    "(restart the node with the new value)")
    return None


def watch_parameters(node, validate=None, apply=None) -> None:
    """After the node's last declaration: check its params files, then refuse every set the table
    forbids or ``validate(params) -> reason | None`` refuses; ``apply(params)`` after a set."""
    state = _table(node)
    check_node_params_files(node, state.sources)
    specs = state.specs

    def on_set(params):
        why = refusal(specs, params)
        if why is None and validate is not None:
            why = validate(params)
        return SetParametersResult(successful=why is None, reason=why or "")

    node.add_on_set_parameters_callback(on_set)
    if apply is not None:
        node.add_post_set_parameters_callback(apply)


def names_node(pattern: str, fqn: str) -> bool:
    """Whether a params-file section ``pattern`` is meant for the node ``fqn`` by its name
    (``/**/formation``, ``/quad1/formation``): it matches and its last name has no wildcard."""
    return "*" not in pattern.rstrip("/").rsplit("/", 1)[-1] and node_matches(pattern, fqn)


def check_node_params_files(node, sources) -> None:
    """A key of a params-file section that names ``node`` which the node does not declare:
    ConfigError naming the file and the key (as ``ros2 param load`` refuses one). Sections for
    every node (``/**``) feed whichever node declares a key, as rcl's do."""
    fqn = node.get_fully_qualified_name()
    for src in sources:
        if src[0] != "file":
            continue
        for pattern, values in load_sections(src[1]):
            if not names_node(pattern, fqn):
                continue
            for key in values:
                if not node.has_parameter(key):
                    raise ConfigError(src[1], key, f"not a parameter of {fqn} (section {pattern}; "
                                                   "docs/parameters.md lists them)")


def check_params_file(path, tables: dict) -> list[ConfigError]:
    """Every problem of a params file against the nodes' tables (``tables``: node name -> specs):
    a section must name a node of ``tables`` (or be for every node, ``/**``); a key in it must be a
    parameter of one of the nodes it is for, of the spec's type, with a value the spec takes."""
    out = []
    for pattern, values in load_sections(path):
        last = pattern.rstrip("/").rsplit("/", 1)[-1]
        if "*" in last:
            nodes = [n for n in tables if re.fullmatch(re.escape(last).replace(r"\*", ".*"), n)]
        else:
            nodes = [last] if last in tables else []
            if not nodes:
                out.append(ConfigError(path, pattern, f"no node is named {last} (nodes: {', '.join(tables)})"))
        for key, value in values.items():
            specs = [s for n in nodes for s in tables[n] if s.name == key]
            if not specs and nodes:
                out.append(ConfigError(path, key, f"not a parameter of {' or '.join(nodes)} (section {pattern})"))
            for s in {id(s): s for s in specs}.values():      # a spec shared by several nodes: once
                why = _type_problem(s, value) or s.problem(value)
                if why is not None:
                    out.append(ConfigError(path, key, why))
    return out


def _type_problem(spec, value) -> str | None:
    try:
        coerce(spec.name, spec.type, value)
    except ParameterTypeError as exc:
        return str(exc)
    return None
