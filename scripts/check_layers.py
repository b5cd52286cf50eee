#!/usr/bin/env python3
"""Check the package layering of src/ (run by tests/structure; exit 1 and one line per violation).

Rules (docs/architecture.md, "Layers"):
1. Package order: ``tsquad_msgs_py`` (runtime) imports none of the others; ``tsquad_dynamics``
   (chapter 3) only the runtime package; ``tsquad_controller`` (chapter 4) dynamics and runtime;
   ``tsquad_formation`` (chapter 5) controller, dynamics and runtime; ``tsquad_bringup`` anything.
2. Below the node shells nothing imports the ROS runtime: in dynamics, controller and formation
   only ``*_node.py`` may import ``rclpy`` or ``tsquad_msgs_py.{runtime,msg,convert,nodekit,
   standalone,rclpy_backend}``.
3. A node module has no import-time side effects: no module-level ``from tsquad_msgs_py.msg
   import ...`` (that binds the message classes to a runtime; use ``from tsquad_msgs_py import
   msg as M`` and ``M.Odometry`` at run time).
4. No module reaches another package's private names: ``from pkg.mod import _x``, importing a
   ``_module`` of another package, or ``alias._x`` on a module imported from another package.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

ALLOWED = {
    "tsquad_msgs_py": set(),
    "tsquad_dynamics": {"tsquad_msgs_py"},
    "tsquad_controller": {"tsquad_dynamics", "tsquad_msgs_py"},
    "tsquad_formation": {"tsquad_controller", "tsquad_dynamics", "tsquad_msgs_py"},
    "tsquad_bringup": {"tsquad_formation", "tsquad_controller", "tsquad_dynamics", "tsquad_msgs_py"},
}
CORE = ("tsquad_dynamics", "tsquad_controller", "tsquad_formation")
RUNTIME = {"rclpy", "tsquad_msgs_py.runtime", "tsquad_msgs_py.msg", "tsquad_msgs_py.convert",
           "tsquad_msgs_py.nodekit", "tsquad_msgs_py.standalone", "tsquad_msgs_py.rclpy_backend"}


def _is_runtime(module: str) -> bool:
    return any(module == r or module.startswith(r + ".") for r in RUNTIME)


def _imports(tree):
    """(lineno, full module, imported names or None, top-level: bool) of every absolute import."""
    top = {id(n) for n in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, None, a.asname or a.name.split(".")[0], id(node) in top
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            for a in node.names:
                yield node.lineno, node.module, a.name, a.asname or a.name, id(node) in top


def check_file(py: Path, pkg: str, rel: str) -> list[str]:
    tree = ast.parse(py.read_text(), str(py))
    out = []
    is_node = py.name.endswith("_node.py")
    foreign_modules: dict[str, str] = {}        # local alias -> module of another tsquad package
    for line, module, name, alias, top in _imports(tree):
        where = f"{rel}:{line}"
        root = module.split(".")[0]
        full = f"{module}.{name}" if name else module
        if root.startswith("tsquad_") and root != pkg:
            if root not in ALLOWED.get(pkg, set()):
                out.append(f"{where}: {pkg} must not import {root} ({full})")
            if name and name.startswith("_") and not name.startswith("__"):
                out.append(f"{where}: private name {name} of {module} imported from {pkg}")
            if any(part.startswith("_") for part in module.split(".")[1:]):
                out.append(f"{where}: private module {module} imported from {pkg}")
            foreign_modules[alias] = full
        if pkg in CORE and not is_node and (_is_runtime(module) or (name and _is_runtime(full))):
            out.append(f"{where}: {rel} is below the node shells but imports the ROS runtime ({full})")
        if is_node and top and module == "tsquad_msgs_py.msg":
            out.append(f"{where}: node module imports message classes at import time "
                       f"(from tsquad_msgs_py.msg import {name}); use 'from tsquad_msgs_py import msg as M'")
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in foreign_modules and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            out.append(f"{rel}:{node.lineno}: private name {node.attr} of {foreign_modules[node.value.id]} "
                       f"used from {pkg}")
    return out


def check(root: Path) -> list[str]:
    out = []
    for pkg_dir in sorted((root / "src").glob("tsquad_*/tsquad_*")):
        pkg = pkg_dir.name
        if pkg not in ALLOWED or not pkg_dir.is_dir():
            continue
        for py in sorted(pkg_dir.rglob("*.py")):
            out += check_file(py, pkg, str(py.relative_to(root)))
    return out


def main(argv=None) -> int:
    root = Path((argv or sys.argv[1:] or [Path(__file__).resolve().parents[1]])[0])
    problems = check(root)
    for p in problems:
        print(p)
    print("layers: " + ("OK" if not problems else f"{len(problems)} violation(s)"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
