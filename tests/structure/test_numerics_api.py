"""The numerics modules say what they export, and the core's public functions say what they take.

Every non-node module of tsquad_dynamics, tsquad_controller and tsquad_formation has an ``__all__``
naming existing public objects, among them every public name the module binds. Every public
function, class and method of the core (model, linearisation, T-S model and its operating points,
LQR, PDC, potentials, offsets, trajectories) has a numpydoc docstring: a summary line, a
``Parameters`` section documenting each argument of its signature (and nothing else; arrays with
their shape), and a ``Returns`` section when it returns a value; as python-control checks its own
(``control/tests/docstrings_test.py``). The sections are read by :func:`sections` below rather than
with the numpydoc package, which would bring Sphinx and some twenty packages into the dev venv for
these two sections.
"""
from __future__ import annotations

import ast
import importlib
import inspect
import re
import textwrap
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PACKAGES = ("tsquad_dynamics", "tsquad_controller", "tsquad_formation")
NUMERICS = sorted(f"{pkg}.{py.stem}" for pkg in PACKAGES for py in (SRC / pkg / pkg).glob("*.py")
                  if py.stem != "__init__" and not py.stem.endswith("_node"))
CORE = ("tsquad_dynamics.model", "tsquad_dynamics.linearize", "tsquad_dynamics.ts_model",
        "tsquad_dynamics.operating_points", "tsquad_controller.lqr", "tsquad_controller.pdc",
        "tsquad_formation.potentials", "tsquad_formation.offsets", "tsquad_formation.trajectories")


def bound_names(tree: ast.Module) -> list[str]:
    """Public names a module binds at top level (def, class, assignment; inside if/try too)."""
    out = []

    def visit(body):
        for n in body:
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                out.append(n.name)
            elif isinstance(n, (ast.Assign, ast.AnnAssign)):
                for t in (n.targets if isinstance(n, ast.Assign) else [n.target]):
                    out.extend(x.id for x in ast.walk(t) if isinstance(x, ast.Name))
            elif isinstance(n, (ast.If, ast.Try)):
                for block in (n.body, n.orelse, getattr(n, "finalbody", []),
                              *[h.body for h in getattr(n, "handlers", [])]):
                    visit(block)
    visit(tree.body)
    return [n for n in dict.fromkeys(out) if not n.startswith("_")]


def test_the_numerics_modules_are_found():
    assert len(NUMERICS) > 40 and set(CORE) <= set(NUMERICS)


@pytest.mark.parametrize("name", NUMERICS)
def test_all_lists_the_public_names(name):
    mod = importlib.import_module(name)
    assert isinstance(getattr(mod, "__all__", None), list), f"{name} has no __all__ list"
    exported = mod.__all__
    assert len(set(exported)) == len(exported), f"{name}.__all__ repeats a name"
    bad = [n for n in exported if n.startswith("_") or not hasattr(mod, n)]
    assert not bad, f"{name}.__all__ names private or missing objects: {bad}"
    tree = ast.parse(Path(mod.__file__).read_text())
    missing = [n for n in bound_names(tree) if hasattr(mod, n) and n not in exported]
    assert not missing, f"{name}.__all__ lacks its public names {missing}"


# --- numpydoc sections -------------------------------------------------------------------------
_HEADER = re.compile(r"^(\w[\w ]*)\n-{3,}\n", re.M)


def sections(doc: str) -> dict[str, list[tuple[str, str, str]]]:
    """``{"Summary": [...], "Parameters": [(names, type, description)], "Returns": [...], ...}`` of a
    numpydoc docstring: each section is its header underlined with dashes; an entry is a line at
    the section's indentation (``name : type``, ``a, b : type`` or, in Returns, just a type) and
    the more-indented lines under it."""
    doc = inspect.cleandoc(doc)
    parts = _HEADER.split(doc)
    out = {"Summary": [("", "", parts[0].strip())]}
    for title, body in zip(parts[1::2], parts[2::2]):
        entries = []
        for line in textwrap.dedent(body).splitlines():
            if line.strip() and not line[0].isspace():
                head, _, typ = line.partition(" : ")
                entries.append([head.strip(), typ.strip(), ""])
            elif line.strip() and entries:
                entries[-1][2] += " " + line.strip()
        out[title.strip()] = [tuple(e) for e in entries]
    return out


def _returns_value(fn) -> bool:
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError):
        return True
    fdef = tree.body[0]
    nested = {id(n) for d in ast.walk(fdef) if isinstance(d, (ast.FunctionDef, ast.Lambda)) and d is not fdef
              for n in ast.walk(d)}
    return any(isinstance(n, ast.Return) and n.value is not None and id(n) not in nested for n in ast.walk(fdef))


def _doc_problems(where: str, obj, fn, needs_returns: bool) -> list[str]:
    doc = obj.__doc__
    if not doc or not doc.strip():
        return [f"{where}: no docstring"]
    s = sections(doc)
    out = []
    summary = s["Summary"][0][2]
    if not summary or "\n" in inspect.cleandoc(doc).split("\n\n")[0]:
        out.append(f"{where}: the summary is not one line followed by a blank line")
    args = [p for p in inspect.signature(fn).parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
    documented = {n.strip().lstrip("*"): (typ, desc) for names, typ, desc in s.get("Parameters", [])
                  for n in names.split(",")}
    out += [f"{where}: parameter {p.name} not in Parameters" for p in args if p.name not in documented]
    out += [f"{where}: Parameters documents {n}, which it does not take" for n in documented
            if n not in {p.name for p in args}]
    out += [f"{where}: parameter {n} has no description" for n, (typ, desc) in documented.items()
            if not desc.strip()]
    out += [f"{where}: array parameter {n} states no shape" for n, (typ, desc) in documented.items()
            if "array" in typ and "(" not in typ + desc]
    if needs_returns and not s.get("Returns"):
        out.append(f"{where}: returns a value but has no Returns section")
    return out


def _public_objects(mod):
    for name in mod.__all__:
        obj = getattr(mod, name)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == mod.__name__:
            yield name, obj


def core_doc_problems(name: str) -> list[str]:
    mod = importlib.import_module(name)
    out = []
    for qual, obj in _public_objects(mod):
        if inspect.isfunction(obj):
            out += _doc_problems(f"{name}.{qual}", obj, obj, _returns_value(obj))
            continue
        out += _doc_problems(f"{name}.{qual}", obj, obj, False)
        for attr, member in vars(obj).items():
            if attr.startswith("_"):
                continue
            where = f"{name}.{qual}.{attr}"
            if isinstance(member, property):
                if not (member.fget.__doc__ or "").strip():
                    out.append(f"{where}: no docstring")
            elif isinstance(member, (staticmethod, classmethod)) or inspect.isfunction(member):
                fn = getattr(member, "__func__", member)
                out += _doc_problems(where, fn, fn, _returns_value(fn))
    return out


@pytest.mark.parametrize("name", CORE)
def test_core_public_api_has_numpydoc_docstrings(name):
    problems = core_doc_problems(name)
    assert not problems, "\n".join(problems)


def test_the_docstring_check_finds_what_is_missing():
    """The check is not vacuous: an undocumented argument, a stray one, a missing Returns, an array
    without a shape and a two-line summary are each reported."""
    def bad(x, k=1.0):
        """Do
        something.

        Parameters
        ----------
        x : ndarray
            The input.
        y : float
            Not an argument.
        """
        return x * k
    problems = _doc_problems("bad", bad, bad, _returns_value(bad))
    assert problems == ["bad: the summary is not one line followed by a blank line",
                        "bad: parameter k not in Parameters", "bad: Parameters documents y, which it does not take",
                        "bad: array parameter x states no shape", "bad: returns a value but has no Returns section"]

    def good(x, k=1.0):
        """Scale an array.

        Parameters
        ----------
        x : ndarray, shape (N, 3)
            Positions, m.
        k : float
            Gain, 1.

        Returns
        -------
        ndarray, shape (N, 3)
            ``k x``, m.
        """
        return x * k
    assert _doc_problems("good", good, good, _returns_value(good)) == []
