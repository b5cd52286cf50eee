"""Only standalone/dds_private.py touches cyclonedds-python's private API (scripts/check_dds_private.py);
the checker catches each kind of private use, and the door lists every private name it uses."""
from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tsquad_msgs_py.standalone import dds_private

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("check_dds_private", ROOT / "scripts" / "check_dds_private.py")
checker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checker)


@pytest.fixture(scope="module")
def private():
    return dds_private.private_attribute_names()


def test_no_module_but_the_door_touches_cyclonedds_private_names(private):
    assert checker.check(ROOT, private) == []


@pytest.mark.parametrize("line, expect", [
    ("from cyclonedds._clayer import ddspy_take", "private cyclonedds module cyclonedds._clayer"),
    ("import cyclonedds.idl._xt_builder as xb", "private cyclonedds module cyclonedds.idl._xt_builder"),
    ("from cyclonedds.idl._support import Endianness", "private cyclonedds module cyclonedds.idl._support"),
    ("from cyclonedds.idl import _xt_builder", "private name _xt_builder of cyclonedds.idl"),
    ("from cyclonedds.internal import c_call", "private cyclonedds module cyclonedds.internal"),
    ("n = self._reader._ref", "self._reader._ref uses the cyclonedds private name _ref"),
    ("n = ws._waitset_wait(0, None, 0, 0)", "ws._waitset_wait uses the cyclonedds private name _waitset_wait"),
    ("v2 = getattr(writer, '_use_version_2', True)", "uses the cyclonedds private name _use_version_2"),
    ("info = T.__idl__._xt_bytedata", "uses the cyclonedds private name __idl__"),
])
def test_a_private_use_is_reported_with_file_line_and_name(tmp_path, private, line, expect):
    f = tmp_path / "tests" / "test_x.py"
    f.parent.mkdir()
    f.write_text("import os\n\n" + line + "\n")
    problems = checker.check(tmp_path, private)
    assert len(problems) >= 1 and all(p.startswith("tests/test_x.py:3: ") for p in problems), problems
    assert any(expect in p for p in problems), problems


def test_public_api_and_own_attributes_are_not_reported(tmp_path, private):
    f = tmp_path / "src" / "m.py"
    f.parent.mkdir()
    f.write_text("from cyclonedds.idl import Endianness, IdlStruct\nfrom cyclonedds.core import WaitSet\n"
                 "class A:\n    def f(self):\n        return self._ref, self._lock\n")
    assert checker.check(tmp_path, private) == []


def test_the_command_fails_on_a_private_use(tmp_path):
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "b.py").write_text("def f(r):\n    return r._ref\n")
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "check_dds_private.py"), str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "bench/b.py:2: r._ref" in r.stdout


def test_the_door_lists_every_private_name_it_uses(private):
    """check_surface() checks what SURFACE / INSTANCE_SURFACE list: every private attribute the door
    touches, every function it takes from cyclonedds._clayer and every private module it imports."""
    tree = ast.parse((ROOT / checker.DOOR).read_text())
    listed = {p for item in dds_private.SURFACE for p in re.split(r"[:.]", item)}
    listed |= {p for _, path in dds_private.INSTANCE_SURFACE for p in path.split(".")}
    used = {attr for _, attr, _ in checker._attribute_uses(tree, private)}
    used |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Call)
             and isinstance(n.value.func, ast.Name) and n.value.func.id == "_c"}
    modules = {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "attr", "")
               == "import_module" and n.args and isinstance(n.args[0], ast.Constant)}
    assert used and used <= listed, sorted(used - listed)
    assert {m for m in modules if checker._private_module(m)} <= {i.split(":")[0] for i in dds_private.SURFACE}


def _requirement(text: str, name: str) -> str:
    return next(line.split("#")[0].strip() for line in text.splitlines() if line.startswith(name))


def test_the_pin_and_the_extras_are_the_versions_the_door_was_written_for():
    assert _requirement((ROOT / "requirements.txt").read_text(), "cyclonedds") == \
        "cyclonedds==" + dds_private.WRITTEN_AGAINST
    for pkg in ("tsquad_msgs_py", "tsquad_bringup"):
        setup = (ROOT / "src" / pkg / "setup.py").read_text()
        assert f'"cyclonedds{dds_private.SUPPORTED}"' in setup, pkg
