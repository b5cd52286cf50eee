#!/usr/bin/env python3
"""Check that only ``tsquad_msgs_py/standalone/dds_private.py`` touches cyclonedds-python's private
API (run by tests/structure; exit 1 and one line per use found elsewhere).

Looked for in every ``*.py`` of src/, tests/, bench/ and scripts/:
1. an import of a private cyclonedds module or name: ``cyclonedds._clayer``,
   ``cyclonedds.idl._support``, ``from cyclonedds.x import _y``, ``cyclonedds.internal``;
2. ``__idl__`` or a private attribute of a cyclonedds object (``reader._ref``,
   ``ws._waitset_wait``, ``getattr(w, "_use_version_2")``...): an attribute whose name is one of
   the private names of the cyclonedds classes tsquad holds (``dds_private.private_attribute_names``,
   read from the installed cyclonedds), on anything but ``self``/``cls``. A tsquad object's own
   attribute that happens to share such a name is listed in ``OWN`` with what it is.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

DOOR = "src/tsquad_msgs_py/tsquad_msgs_py/standalone/dds_private.py"
DIRS = ("src", "tests", "bench", "scripts")
#: (file name, expression): tsquad attributes named like a cyclonedds private one
OWN = {
    ("rosout.py", "node._lock"),                   # the standalone Node's lock
    ("test_monitor_records.py", "from_odom._ref"),  # GraphMonitor._ref: its reference callback
}
ACCESSORS = {"getattr", "hasattr", "setattr", "delattr"}


def _private_module(module: str) -> bool:
    parts = module.split(".")
    return parts[0] == "cyclonedds" and any(p.startswith("_") or p == "internal" for p in parts[1:])


def _import_problems(tree, rel: str) -> list[str]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [f"{rel}:{node.lineno}: imports the private cyclonedds module {a.name}"
                    for a in node.names if _private_module(a.name)]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if _private_module(node.module):
                out.append(f"{rel}:{node.lineno}: imports from the private cyclonedds module {node.module}")
            elif node.module.split(".")[0] == "cyclonedds":
                out += [f"{rel}:{node.lineno}: imports the private name {a.name} of {node.module}"
                        for a in node.names if a.name.startswith("_") or _private_module(f"{node.module}.{a.name}")]
    return out


def _attribute_uses(tree, private: frozenset):
    """(line, attribute, expression) of every private-named attribute use not on self/cls."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in private:
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                yield node.lineno, node.attr, ast.unparse(node)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ACCESSORS
              and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)
              and node.args[1].value in private):
            yield node.lineno, node.args[1].value, ast.unparse(node)


def check_file(py: Path, rel: str, private: frozenset) -> list[str]:
    tree = ast.parse(py.read_text(), str(py))
    out = _import_problems(tree, rel)
    for line, attr, expr in _attribute_uses(tree, private):
        if (py.name, expr) not in OWN:
            out.append(f"{rel}:{line}: {expr} uses the cyclonedds private name {attr} (go through {DOOR})")
    return out


def check(root: Path, private: frozenset | None = None) -> list[str]:
    if private is None:
        from tsquad_msgs_py.standalone.dds_private import private_attribute_names
        private = private_attribute_names()
    out = []
    for d in DIRS:
        for py in sorted((root / d).rglob("*.py")):
            rel = py.relative_to(root).as_posix()
            if rel != DOOR and ".egg-info" not in rel:
                out += check_file(py, rel, private)
    return out


def main(argv=None) -> int:
    root = Path((argv or sys.argv[1:] or [Path(__file__).resolve().parents[1]])[0])
    problems = check(root)
    for p in problems:
        print(p)
    print("dds private: " + ("OK" if not problems else f"{len(problems)} use(s) outside {DOOR}"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
