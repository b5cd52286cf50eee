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
5. Sub-packages are layered too (``SUBPACKAGES``). In ``tsquad_bringup``: ``graph`` (the graph run:
   fleet description, stages, monitor, metrics) imports no other part of bringup; ``net`` (hosts,
   clock, links) and ``faults`` may use ``graph`` but not each other; the package's own modules
   (``launcher``, which puts the three together, and the node shells) may use all three; ``cli`` may
   use everything. So ``graph`` reaches the hosts and the supervisor only through the hook objects
   it is handed (``tsquad_bringup.graph.hooks``). A sub-package not in the table is reported.
   Imports count wherever they are, in a function too: a late import still makes the dependency.
6. No import cycle between the modules of src/ (``KNOWN_CYCLES`` lists the ones being cut). Every
   import counts, at module level or in a function (a function-level import that dodges a cycle is
   not a fix: move the shared piece to a third module); ``if TYPE_CHECKING:`` blocks do not. An import
   leads to the module it names (``from P import n``: to ``P.n`` if that is a module, else to ``P``);
   the parent packages a dotted import runs first are not counted.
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


def check(root: Path, known_cycles=None) -> list[str]:
    out = []
    for pkg_dir in sorted((root / "src").glob("tsquad_*/tsquad_*")):
        pkg = pkg_dir.name
        if pkg not in ALLOWED or not pkg_dir.is_dir():
            continue
        for py in sorted(pkg_dir.rglob("*.py")):
            out += check_file(py, pkg, str(py.relative_to(root)))
    graph = import_graph(root)
    out += check_subpackages(root, graph)
    out += check_cycles(graph, KNOWN_CYCLES if known_cycles is None else known_cycles)
    return out


# --- rules 5 and 6: the module graph ----------------------------------------------------------------

#: package -> {sub-package ("" = the package's own modules): the sub-packages it may import}
SUBPACKAGES = {
    "tsquad_bringup": {
        "graph": set(),
        "net": {"graph"},
        "faults": {"graph"},
        "": {"graph", "net", "faults"},
        "cli": {"graph", "net", "faults", ""},
    },
}

#: import cycles being cut elsewhere, each the exact set of modules of one cycle
KNOWN_CYCLES = ()


def _modules(root: Path) -> dict[str, tuple[Path, bool]]:
    """{dotted module name: (file, is a package)} of every module of the tsquad packages in src/."""
    out = {}
    for pkg_dir in sorted((root / "src").glob("tsquad_*/tsquad_*")):
        if pkg_dir.name not in ALLOWED or not pkg_dir.is_dir():
            continue
        for py in sorted(pkg_dir.rglob("*.py")):
            parts = py.relative_to(pkg_dir.parent).with_suffix("").parts
            is_pkg = parts[-1] == "__init__"
            out[".".join(parts[:-1] if is_pkg else parts)] = (py, is_pkg)
    return out


def _runtime_imports(tree):
    """Every import node that runs (in ``if TYPE_CHECKING:`` blocks, none does)."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for b in node.body for n in ast.walk(b)}
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in skip]


def _targets(node, name: str, is_pkg: bool, modules) -> list[str]:
    """The modules of src/ one import node leads to (rule 6's definition)."""
    if isinstance(node, ast.Import):
        wanted = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            here = name.split(".") if is_pkg else name.split(".")[:-1]
            here = here[:len(here) - (node.level - 1)]
            base = ".".join(here + ([node.module] if node.module else []))
        wanted = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
    out = []
    for w in wanted:
        while w and w not in modules:
            w = w.rpartition(".")[0]
        if w and w != name:
            out.append(w)
    return out


def import_graph(root: Path) -> dict[str, dict[str, tuple[str, int]]]:
    """{module: {module it imports: (file relative to root, line)}} over src/, every import counted."""
    modules = _modules(root)
    graph: dict[str, dict[str, tuple[str, int]]] = {}
    for name, (py, is_pkg) in modules.items():
        edges = graph.setdefault(name, {})
        for node in _runtime_imports(ast.parse(py.read_text(), str(py))):
            for target in _targets(node, name, is_pkg, modules):
                edges.setdefault(target, (str(py.relative_to(root)), node.lineno))
    return graph


def _unit(module: str, packages: set) -> tuple[str, str]:
    """(package, sub-package or "" for the package's own modules) of a dotted module name."""
    parts = module.split(".")
    return parts[0], (parts[1] if ".".join(parts[:2]) in packages and len(parts) > 1 else "")


def check_subpackages(root: Path, graph) -> list[str]:
    """Rule 5: every import between two sub-packages of a package is one ``SUBPACKAGES`` allows."""
    out = []
    for pkg, layers in SUBPACKAGES.items():
        pkg_dir = next(iter((root / "src").glob(f"*/{pkg}")), None)
        for sub in sorted(p.name for p in (pkg_dir.iterdir() if pkg_dir else []) if (p / "__init__.py").is_file()):
            if sub not in layers:
                out.append(f"{pkg_dir.relative_to(root)}/{sub}: sub-package {pkg}.{sub} has no layer in "
                           f"check_layers.SUBPACKAGES (say what it may import)")
    packages = {name for name, (_, is_pkg) in _modules(root).items() if is_pkg}
    for module, edges in sorted(graph.items()):
        pkg, unit = _unit(module, packages)
        if pkg not in SUBPACKAGES or unit not in SUBPACKAGES[pkg]:
            continue
        for target, (rel, line) in sorted(edges.items()):
            t_pkg, t_unit = _unit(target, packages)
            if t_pkg == pkg and t_unit != unit and t_unit not in SUBPACKAGES[pkg][unit]:
                src = f"{pkg}.{unit}" if unit else f"{pkg}'s own modules"
                dst = f"{pkg}.{t_unit}" if t_unit else f"{pkg}'s own modules"
                out.append(f"{rel}:{line}: {src} must not import {dst} ({target})")
    return out


def _strongly_connected(graph) -> list[list[str]]:
    """Tarjan's strongly connected components of more than one module (iterative)."""
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, {})))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    comps.append(sorted(comp))
    return comps


def _cycle_path(graph, comp: list[str]) -> list[str]:
    """One cycle through ``comp``'s first module, as the list of modules (first = last)."""
    members, start = set(comp), comp[0]
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        for w in sorted(graph[path[-1]]):
            if w == start:
                return path + [start]
            if w in members and w not in seen:
                seen.add(w)
                paths.append(path + [w])
    return comp + [start]


def check_cycles(graph, known=KNOWN_CYCLES) -> list[str]:
    """Rule 6: no import cycle; a known one must still be there (else: remove it from the list)."""
    out, found = [], set()
    for comp in _strongly_connected(graph):
        if frozenset(comp) in known:
            found.add(frozenset(comp))
            continue
        path = _cycle_path(graph, comp)
        steps = [f"{a} -> {b} ({graph[a][b][0]}:{graph[a][b][1]})" for a, b in zip(path, path[1:])]
        out.append(f"{graph[path[0]][path[1]][0]}: import cycle between {len(comp)} modules: " + "; ".join(steps))
    for cycle in known:
        if cycle not in found:
            out.append(f"scripts/check_layers.py: the known import cycle {sorted(cycle)} no longer occurs: "
                       "remove it from KNOWN_CYCLES")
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
