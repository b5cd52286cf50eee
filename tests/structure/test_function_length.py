"""No function or method body over ``MAX_LINES`` lines in src/, bench/, scripts/ and .ci/ (developers'
guide: small, named steps), outside the compiled kernels listed in ``KERNELS``.

A body's lines run from its first statement after the docstring to its last line: the signature,
decorators and docstring do not count (a numpydoc docstring with Parameters and Returns is often
longer than the code it documents, and documentation should not be what forces a split).
Nested functions count on their own and inside their parent.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAX_LINES = 60
TREES = ("src", "bench", "scripts", ".ci")

#: the numba kernels (``path::qualified name``) and why each is one long function
KERNELS = {
    "src/tsquad_controller/tsquad_controller/sweep_kernel.py::run_batch":
        "the robustness sweep's whole flight loop in nopython code: every vehicle's control law, plant, "
        "disturbances and metrics per step without returning to Python, the point of the kernel",
    "src/tsquad_formation/tsquad_formation/comm_kernel.py::run_comm":
        "the delayed-network fleet loop compiled as one: its per-step helpers are already numba-inlined "
        "(as plain calls they cost ~35 % of the real-time factor, comm_kernel's docstring)",
    "src/tsquad_formation/tsquad_formation/fleet_kernel.py::run":
        "the offline fleet loop written out on purpose: calling even inlined helpers measured 4-9 % slower "
        "(fleet_kernel's docstring)",
}

#: long functions other work is splitting now; each leaves the list when its work is merged
BEING_SPLIT: set = set()


def functions(tree: ast.AST, prefix: str = ""):
    """(qualified name, def node) of every function and method, nested ones included."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield prefix + node.name, node
            yield from functions(node, prefix + node.name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from functions(node, prefix + node.name + ".")
        else:
            yield from functions(node, prefix)


def body_lines(fn: ast.FunctionDef) -> int:
    body = fn.body
    if len(body) > 1 and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return fn.end_lineno - body[0].lineno + 1


def lengths(root: Path) -> dict[str, tuple[int, ast.FunctionDef]]:
    """{``path::qualified name``: (body lines, def node)} of every function of ``TREES``."""
    out = {}
    for top in TREES:
        for py in sorted((root / top).rglob("*.py")):
            if ".egg-info" in str(py) or "__pycache__" in py.parts:
                continue
            rel = py.relative_to(root).as_posix()
            for name, fn in functions(ast.parse(py.read_text(), str(py))):
                out[f"{rel}::{name}"] = (body_lines(fn), fn)
    return out


@pytest.fixture(scope="module")
def measured():
    return lengths(ROOT)


def test_no_function_body_is_over_the_limit(measured):
    exempt = set(KERNELS) | BEING_SPLIT
    long = {k: n for k, (n, _) in measured.items() if n > MAX_LINES and k not in exempt}
    assert not long, (f"function bodies over {MAX_LINES} lines (split them into named steps): "
                      + ", ".join(f"{k} ({n})" for k, n in sorted(long.items())))


def test_the_exempt_list_is_short_and_true(measured):
    """Every exempt name exists and is still over the limit (else it leaves the list); the permanent
    ones are numba kernels (a ``jit`` decorator) with a reason."""
    for key in set(KERNELS) | BEING_SPLIT:
        assert key in measured, f"{key}: no such function (renamed or moved? update the list)"
        assert measured[key][0] > MAX_LINES, f"{key}: {measured[key][0]} lines now: remove it from the list"
    for key, why in KERNELS.items():
        decorators = [ast.unparse(d) for d in measured[key][1].decorator_list]
        assert any("jit" in d for d in decorators), f"{key}: not a compiled kernel ({decorators})"
        assert len(why) > 40, key
    assert len(KERNELS) + len(BEING_SPLIT) <= 10


def test_the_measure_counts_the_body_without_its_docstring_and_nested_functions():
    tree = ast.parse("class C:\n    def m(self,\n          a):\n        '''doc\n\n        more'''\n"
                     "        def inner():\n            return 1\n        return inner\n")
    got = {name: body_lines(fn) for name, fn in functions(tree)}
    assert got == {"C.m": 3, "C.m.inner": 1}
    only_doc = ast.parse("def f():\n    '''doc'''\n")      # a body that is only its docstring: 1 line
    assert body_lines(only_doc.body[0]) == 1
