"""A node process refuses scipy.linalg to numba's BLAS probe only (tsquad_msgs_py.lean_imports):
the compiled plant and PDC step still load and compute eq. 3.2 / eq. 4.5 as the numpy path does,
scipy.linalg is never imported for them, and anyone else in the process can still import it."""
import json
import subprocess
import sys

import pytest

from tsquad_dynamics import compiled

CODE = """
import json, sys
from tsquad_msgs_py import lean_imports
if sys.argv[1] == "lean":
    lean_imports.install()
import numpy as np
from tsquad_controller.closed_loop import make_closed_loop
from tsquad_dynamics.plant import HeldInputPlant
ctrl = make_closed_loop("original", plant="nonlinear", backend="numpy").controller
rng = np.random.default_rng(7)
x = rng.uniform(-0.3, 0.3, 12); r = np.zeros(12); r[[6, 8, 10]] = (1.0, -2.0, 3.0)
compiled_step = ctrl.compile_step()
u_fast = ctrl.control_one(x, r)
u_numpy = ctrl.control(x[None], r[None])[0]
plant = HeldInputPlant(ctrl.p)
warm = plant.warm_in_background(); warm.wait(60)
plant.set_command(u_numpy)
compiled_plant = plant.active_backend == "numba"
x_fast = plant.advance(x, 2e-3, 5)
plant.backend = "numpy"
x_numpy = plant.advance(x, 2e-3, 5)
before = "scipy.linalg" in sys.modules
import scipy.linalg                     # not numba's probe: allowed
print(json.dumps({"compiled_step": compiled_step, "compiled_plant": compiled_plant,
                  "u_equal": bool(np.allclose(u_fast, u_numpy, rtol=1e-12, atol=1e-12)),
                  "x_equal": bool(np.allclose(x_fast, x_numpy, rtol=1e-12, atol=1e-12)),
                  "scipy_linalg_before": before, "scipy_linalg_after": "scipy.linalg" in sys.modules}))
"""


def _run(mode):
    r = subprocess.run([sys.executable, "-c", CODE, mode], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed: nothing compiled to load")
def test_a_node_process_loads_its_compiled_code_without_scipy_linalg():
    lean, base = _run("lean"), _run("base")
    assert base["scipy_linalg_before"]          # numba's probe imports it (what lean_imports saves)
    assert not lean["scipy_linalg_before"]
    assert lean["scipy_linalg_after"]           # refused to the probe only
    for got in (lean, base):
        assert got["compiled_step"] is True and got["compiled_plant"] is True
        assert got["u_equal"] and got["x_equal"]
