"""run_node's exit codes: a bad parameter or config is 2 and says so; a bug is 1 with its traceback."""
import subprocess
import sys

import pytest

PROGRAM = """
import sys
from tsquad_msgs_py.nodekit import run_node
from tsquad_msgs_py.params_file import ConfigError
def config_error():
    raise ConfigError("controller.yaml", "controller.R_diag", "all entries must be > 0")
def bug():
    raise TypeError("unsupported operand type(s) for +: 'int' and 'str'")
sys.exit(run_node({kind}, ["node"], "test_node"))
"""


@pytest.mark.parametrize("kind, code, says, not_says", [
    ("config_error", 2, "bad parameter or configuration, not starting: controller.yaml: controller.R_diag",
     "Traceback"),
    ("bug", 1, "Traceback", "bad parameter"),
])
def test_only_config_errors_exit_2(kind, code, says, not_says):
    r = subprocess.run([sys.executable, "-c", PROGRAM.format(kind=kind)], capture_output=True, text=True, timeout=60)
    assert r.returncode == code, r.stderr
    assert says in r.stderr and not_says not in r.stderr
