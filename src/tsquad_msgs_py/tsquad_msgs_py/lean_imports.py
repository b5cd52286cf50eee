"""Imports a node process does without (installed by ``nodekit.run_node`` and ``spin_composed``).

numba, when its CPU target first loads (a node's first compiled call: the plant's RK4, the
controller's PDC step), probes for a BLAS by importing ``scipy.linalg`` (``numba.np.linalg.
ensure_blas``): 0.3 s of CPU per process, which a fleet's start pays once per vehicle process
(41 vehicles: ~12 s of CPU on two cores). No compiled function of tsquad calls BLAS or LAPACK
(``np.dot``, ``@``, ``np.linalg`` inside ``@njit``), so in a node process that one import is
refused, for numba's probe only: numba then records "no BLAS", and a compiled function that did
need it would fail to compile, naming scipy. Every other import of ``scipy.linalg``, in the same
process (python-control redesigning gains on a live retune), goes through. Library users' own
processes (a notebook, the offline simulators) are not touched.
"""
from __future__ import annotations

import sys

_PROBE = "ensure_blas"


class _NoBlasProbe:
    """``sys.meta_path`` finder refusing ``scipy.linalg*`` to numba's BLAS probe only."""

    def find_spec(self, name, path=None, target=None):
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            f = sys._getframe(1)
            while f is not None:
                code = f.f_code
                if code.co_name == _PROBE and "numba" in code.co_filename:
                    raise ModuleNotFoundError(f"{name}: not imported for numba's BLAS probe in a node "
                                              "process (tsquad_msgs_py.lean_imports)", name=name)
                f = f.f_back
        return None


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once per process)."""
    if not any(isinstance(f, _NoBlasProbe) for f in sys.meta_path):
        sys.meta_path.insert(0, _NoBlasProbe())
