"""The one reader of the project's params files (``config/*.yaml``, ROS 2 params-file format).

Every parameter file is a ROS 2 params file::

    /**:                      # every node
      ros__parameters:
        quad: {mass_kg: 0.486}    # nested keys become "quad.mass_kg"
    /**/controller:           # every node named controller, in any namespace
      ros__parameters: {odom_timeout_s: 0.1}
    /quad1/controller:        # one node by fully qualified name
      ros__parameters: {ops: uniform}

so the same file feeds ``ros2 run ... --ros-args --params-file``, both runtimes (the standalone
runtime's parameter overrides, :mod:`tsquad_msgs_py.params`) and the offline simulators. Which
sections apply to a node follows rcl: every section whose name matches the node's fully
qualified name (``*`` one name, ``**`` any number of namespace levels), in file order, later
entries winning. Values are validated with errors that name the file and the field
(:class:`Fields`). No ROS import.
"""
from __future__ import annotations

import copy
import functools
import math
import os
import re
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import yaml


class ConfigError(ValueError):
    """A configuration file is missing, malformed or holds a bad value.

    The message always starts with ``<file>: <field>:`` so the user knows what
    to fix.
    """

    def __init__(self, path: str | os.PathLike | None, field: str | None, problem: str):
        self.path = str(path) if path is not None else "<config>"
        self.field = field
        where = f"{self.path}: {field}" if field else self.path
        super().__init__(f"{where}: {problem}")


def config_dir() -> Path:
    """The directory holding ``quadrotor.yaml`` and the other config files.

    Order: ``$TSQUAD_CONFIG_DIR``; the ``config/`` folder of the source tree
    this package was imported from (editable and symlink installs); ``config/``
    in the current directory or one of its parents; ``share/tsquad_bringup/config``
    of an installed workspace (``$AMENT_PREFIX_PATH``, then this Python's prefix).
    """
    env = os.environ.get("TSQUAD_CONFIG_DIR")
    if env:
        return Path(env)
    starts = [Path(__file__).resolve().parent, Path.cwd().resolve()]
    for start in starts:
        for folder in (start, *start.parents):
            candidate = folder / "config"
            if (candidate / "quadrotor.yaml").is_file():
                return candidate
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in (*prefixes, sys.prefix):
        candidate = Path(prefix) / "share" / "tsquad_bringup" / "config"
        if (candidate / "quadrotor.yaml").is_file():
            return candidate
    raise ConfigError(None, None, "cannot find the config/ directory; set TSQUAD_CONFIG_DIR")


def resolve(path_or_name: str | os.PathLike, subdir: str = "") -> Path:
    """A config file given as a path, or as a bare name looked up in ``config_dir()/subdir``."""
    p = Path(path_or_name)
    has_suffix = p.suffix in (".yaml", ".yml")
    if p.is_file() or (has_suffix and p.parent != Path(".")):
        return p        # an explicit path (a missing one is reported by the reader)
    base = config_dir() / subdir if subdir else config_dir()
    return base / (p.name if has_suffix else f"{p.name}.yaml")


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, Mapping):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value


def load_sections(path: str | os.PathLike) -> list[tuple[str, dict[str, Any]]]:
    """[(node pattern, {dotted name: value})] of a params file, in file order.

    Nested node keys (``quad1: {controller: {ros__parameters: ...}}``) are joined into one
    pattern (``/quad1/controller``), as rcl reads them.

    Raises
    ------
    ConfigError
        if the file is missing, not YAML, or not shaped as a params file (naming the entry).
    """
    return copy.deepcopy(_sections(path))


def _sections(path: str | os.PathLike) -> list[tuple[str, dict[str, Any]]]:
    """:func:`load_sections` as parsed and kept (``_SECTIONS``): not to be changed by the caller."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, None, f"not UTF-8 text: {exc}") from None
    key = (str(path), text)
    got = _SECTIONS.get(key)
    if got is None:
        got = _parse_sections(path, text)
        if len(_SECTIONS) >= _SECTIONS_MAX:
            _SECTIONS.pop(next(iter(_SECTIONS)))
        _SECTIONS[key] = got
    return got


#: parsed files by (path, text): a launcher reads the same few files for every node of a fleet (a
#: 16-vehicle flight asked ~1,200 times), and YAML parsing was seconds of its start-up and its end
_SECTIONS: dict = {}
_SECTIONS_MAX = 64


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """libyaml's safe parser where PyYAML was built with it (the PyPI wheels are), else the pure-Python
    one; a ``!!python/tuple`` is read as a list, as rcl's parser reads it: launch_ros writes the
    parameters a launch file gives a Node with ``yaml.dump``, its lists as tuples."""


_Loader.add_constructor("tag:yaml.org,2002:python/tuple", lambda loader, node: loader.construct_sequence(node))
_LOADER = _Loader


def _parse_sections(path: Path, text: str) -> list[tuple[str, dict[str, Any]]]:
    try:
        doc = yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader (CSafeLoader or SafeLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(path, None, f"not valid YAML: {exc}") from None
    if doc is None:
        return []
    if not isinstance(doc, Mapping):
        raise ConfigError(path, None, "expected a mapping of node names to {ros__parameters: ...}")
    out: list[tuple[str, dict[str, Any]]] = []

    def walk(ns: str, node: Mapping) -> None:
        for key, val in node.items():
            key = str(key)
            if key == "ros__parameters":
                if not isinstance(val, Mapping):
                    raise ConfigError(path, f"{ns or '/'}.ros__parameters", "must be a mapping")
                flat: dict[str, Any] = {}
                _flatten("", val, flat)
                out.append((ns if ns.startswith("/") else "/" + ns, flat))
            elif isinstance(val, Mapping):
                walk((ns.rstrip("/") + "/" + key.strip("/")) if ns else key, val)
            else:
                raise ConfigError(path, key, f"entry under {ns or '/'!r} is neither a node nor ros__parameters")

    walk("", doc)
    return out


@functools.lru_cache(maxsize=4096)
def _pattern_regex(pattern: str) -> re.Pattern:
    parts = []
    for tok in pattern.strip("/").split("/"):
        if tok == "**":
            parts.append(r"(?:/[^/]+)*")
        else:
            parts.append("/" + re.escape(tok).replace(r"\*", "[^/]*"))
    return re.compile("^" + "".join(parts) + "$")


def node_matches(pattern: str, fqn: str) -> bool:
    """Whether a params-file section ``pattern`` applies to the node ``fqn`` (rcl's rules)."""
    if pattern == fqn:
        return True
    return bool(_pattern_regex(pattern).match(fqn))


def read_params_file(path: str | os.PathLike, node: str = "/**") -> dict[str, Any]:
    """Parameters a params file gives the node ``node`` (a fully qualified name), flattened.

    Every section whose pattern matches ``node`` applies, in file order (later wins). The
    default ``/**`` reads what the file gives every node (sections ``/**`` and ``/*``).

    Raises
    ------
    ConfigError
        if the file is missing, not YAML, not a params file, or has no section for ``node``.
    """
    fqn = "/" + node.lstrip("/")
    sections = _sections(path)
    params: dict[str, Any] = {}
    matched = False
    for pattern, values in sections:
        if node_matches(pattern, fqn):
            params.update(values)
            matched = True
    if not matched:
        raise ConfigError(path, None, f"no section for '{fqn}' with 'ros__parameters:' "
                          "(expected a ROS 2 params file)")
    return copy.deepcopy(params)


def node_parameters(files, fqn: str) -> dict[str, Any]:
    """What several params files (applied in order, as ``--params-file`` repeated) give ``fqn``;
    a file with no section for it contributes nothing."""
    out: dict[str, Any] = {}
    fqn = "/" + fqn.lstrip("/")
    for f in files:
        for pattern, values in _sections(f):
            if node_matches(pattern, fqn):
                out.update(values)
    # a copy of only what applies: a launcher asks for every node of a fleet (a 16-vehicle
    # flight's start ~100 times), and copying whole files each time was seconds of it
    return copy.deepcopy(out)


class Fields:
    """Typed, validated access to one file's parameters; every error names file and field.

    Tracks which keys were read so ``finish()`` can reject unknown keys.
    """

    def __init__(self, params: Mapping[str, Any], path: str | os.PathLike):
        self.params = dict(params)
        self.path = str(path)
        self._used: set[str] = set()

    def error(self, field: str, problem: str) -> ConfigError:
        return ConfigError(self.path, field, problem)

    def has(self, name: str) -> bool:
        return name in self.params

    def _get(self, name: str, default: Any) -> Any:
        self._used.add(name)
        if name not in self.params:
            if default is _REQUIRED:
                raise self.error(name, "missing required field")
            return default
        return self.params[name]

    def float(self, name: str, default: Any = None, *, positive: bool = False,
              nonnegative: bool = False, lo: float | None = None, hi: float | None = None) -> float:
        if default is None:
            default = _REQUIRED
        v = self._get(name, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(name, f"expected a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(name, f"must be finite, got {v}")
        if positive and v <= 0:
            raise self.error(name, f"must be > 0, got {v}")
        if nonnegative and v < 0:
            raise self.error(name, f"must be >= 0, got {v}")
        if lo is not None and v < lo:
            raise self.error(name, f"must be >= {lo}, got {v}")
        if hi is not None and v > hi:
            raise self.error(name, f"must be <= {hi}, got {v}")
        return v

    def int(self, name: str, default: Any = None, *, lo: int | None = None) -> int:
        if default is None:
            default = _REQUIRED
        v = self._get(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(name, f"expected an integer, got {v!r}")
        if lo is not None and v < lo:
            raise self.error(name, f"must be >= {lo}, got {v}")
        return v

    def str(self, name: str, default: Any = None, *, choices: Iterable[str] | None = None) -> str:
        if default is None:
            default = _REQUIRED
        v = self._get(name, default)
        if not isinstance(v, str):
            raise self.error(name, f"expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.error(name, f"must be one of {sorted(choices)}, got {v!r}")
        return v

    def bool(self, name: str, default: Any = None) -> bool:
        if default is None:
            default = _REQUIRED
        v = self._get(name, default)
        if not isinstance(v, bool):
            raise self.error(name, f"expected true/false, got {v!r}")
        return v

    def array(self, name: str, shape: tuple[int | None, ...] | None = None, default: Any = None, *,
              positive: bool = False, nonnegative: bool = False) -> np.ndarray:
        """A numeric array; ``shape`` entries of ``None`` accept any length.

        Nested lists give 2-D arrays; a flat list of length rows*cols is reshaped
        when ``shape`` is fully given (ROS 2 parameters are flat arrays).
        """
        if default is None:
            default = _REQUIRED
        v = self._get(name, default)
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(name, f"expected numbers, got {v!r}") from None
        if shape is not None:
            if (arr.ndim == 1 and len(shape) == 2 and None not in shape
                    and arr.size == shape[0] * shape[1]):
                arr = arr.reshape(shape)
            ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
            if not ok:
                want = "x".join("n" if s is None else str(s) for s in shape)
                raise self.error(name, f"expected shape {want}, got {'x'.join(map(str, arr.shape)) or 'scalar'}")
        if not np.all(np.isfinite(arr)):
            raise self.error(name, "must be finite (found NaN or inf)")
        if positive and np.any(arr <= 0):
            raise self.error(name, "all entries must be > 0")
        if nonnegative and np.any(arr < 0):
            raise self.error(name, "all entries must be >= 0")
        return arr

    def finish(self, allowed_extra: Iterable[str] = ()) -> None:
        """Reject keys that were never read (typos would otherwise be ignored silently)."""
        extra = set(allowed_extra)
        unknown = sorted(k for k in self.params if k not in self._used and k not in extra)
        if unknown:
            raise self.error(unknown[0], f"unknown field (known: {', '.join(sorted(self._used))})")


_REQUIRED = object()


def load_fields(path_or_name: str | os.PathLike, subdir: str = "", node: str = "/**") -> Fields:
    """``Fields`` over the params of ``node`` in a config file given by path or name."""
    path = resolve(path_or_name, subdir)
    return Fields(read_params_file(path, node), path)
