#!/usr/bin/env python3
"""Check that every package.xml declares what its package's Python code imports.

For each ``src/<pkg>/package.xml``: parse every ``src/<pkg>/<pkg>/**/*.py`` with ``ast``,
collect the top-level modules imported (module level and inside functions), drop the
standard library and the package itself, map each to its ROS/rosdep key (``numpy`` ->
``python3-numpy``, ``tsquad_msgs_py`` -> ``tsquad_msgs_py``, ...) and require an
``<exec_depend>``/``<depend>`` for it. An import inside ``try: ... except ImportError``
is optional and only reported, as is a module of the package's setup.py ``extras_require``
(a pip-only optional feature). An import line carrying ``# dep-check: ignore`` (with a
reason) is skipped — used where declaring the dependency would make a cycle.
Exit code 1 and one line per missing key when something is undeclared.
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "control": "python3-control",
    "matplotlib": "python3-matplotlib", "numba": "python3-numba", "tqdm": "python3-tqdm",
    "mcap": "python3-mcap", "mcap_ros2": "python3-mcap-ros2-support", "zstandard": "python3-zstandard",
    "lz4": "python3-lz4", "cyclonedds": "python3-cyclonedds", "pytest": "python3-pytest",
    "rclpy": "rclpy", "rosidl_runtime_py": "rosidl_runtime_py",
}
#: ROS packages imported under their own name
for _ros in ("builtin_interfaces", "rcl_interfaces", "std_msgs", "geometry_msgs", "nav_msgs", "trajectory_msgs",
             "visualization_msgs", "rosgraph_msgs", "sensor_msgs", "rmw_dds_common", "rosbag2_py"):
    KEYS[_ros] = _ros


def declared(pkg_xml: Path) -> set[str]:
    root = ET.parse(pkg_xml).getroot()
    tags = ("depend", "exec_depend", "run_depend", "build_export_depend", "test_depend")
    return {e.text.strip() for t in tags for e in root.iter(t) if e.text}


def _optional_lines(tree) -> set[int]:
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Try) and any(
                isinstance(h.type, ast.Name) and h.type.id in ("ImportError", "ModuleNotFoundError")
                or isinstance(h.type, ast.Tuple) and any(getattr(e, "id", "") in ("ImportError", "ModuleNotFoundError")
                                                         for e in h.type.elts) for h in node.handlers):
            for b in node.body:
                for sub in ast.walk(b):
                    if hasattr(sub, "lineno"):
                        lines.add(sub.lineno)
    return lines


def imports(py: Path):
    text = py.read_text()
    tree = ast.parse(text, str(py))
    src = text.splitlines()
    optional = _optional_lines(tree)
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        for n in names:
            line = src[node.lineno - 1]
            if "dep-check: ignore" in line:
                continue
            yield n.split(".")[0], node.lineno in optional, node.lineno


def extras(setup_py: Path) -> set[str]:
    """Top-level modules of setup.py's ``extras_require`` (pip-only optional features)."""
    import re
    try:
        tree = ast.parse(setup_py.read_text())
    except (OSError, SyntaxError):
        return set()
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "extras_require":
            try:
                reqs = ast.literal_eval(node.value)
            except ValueError:
                continue
            for lst in reqs.values():
                for r in lst:
                    out.add(re.split(r"[<>=!~\[; ]", r, maxsplit=1)[0].replace("-", "_").lower())
    return out


def main(root: str = ".") -> int:
    root = Path(root)
    stdlib = set(sys.stdlib_module_names)
    bad = 0
    for pkg_xml in sorted(root.glob("src/*/package.xml")):
        pkg = pkg_xml.parent.name
        have = declared(pkg_xml)
        optional_extras = extras(pkg_xml.parent / "setup.py")
        noted: set[str] = set()
        missing: dict[str, str] = {}
        for py in sorted((pkg_xml.parent / pkg).rglob("*.py")):
            for mod, optional, line in imports(py):
                if mod in stdlib or mod == pkg or mod.startswith("_"):
                    continue
                key = KEYS.get(mod, mod if mod.startswith("tsquad") else f"python3-{mod.replace('_', '-')}")
                if key not in have:
                    where = f"{py.relative_to(root)}:{line}"
                    if optional or mod.lower() in optional_extras:
                        if key not in noted:
                            noted.add(key)
                            print(f"note: {pkg}: optional import {mod!r} ({where}) -> {key} not declared")
                    else:
                        missing.setdefault(key, where)
        for key, where in sorted(missing.items()):
            print(f"MISSING: {pkg}/package.xml does not declare <exec_depend>{key}</exec_depend> "
                  f"(imported at {where})")
            bad += 1
    print("package.xml dependencies: " + ("OK" if not bad else f"{bad} missing"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
