"""Operating-point sets (thesis Tables 3.1-3.3 and 3.5-3.6) read from ``config/ops/*.yaml``."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from tsquad_dynamics.model import DPHI, DPSI, DTHETA, PHI, PSI, THETA
from tsquad_msgs_py.params_file import load_fields

__all__ = ["OperatingPoints", "load_operating_points"]


_ROWS = (("phi", PHI), ("dphi", DPHI), ("theta", THETA), ("dtheta", DTHETA), ("psi", PSI),
         ("dpsi", DPSI))


@dataclass(frozen=True)
class OperatingPoints:
    """M operating points with their Gaussian membership parameters.

    states : (M, 12) operating states (positions and velocities 0), rad, rad/s.
    centres, sigmas : (M, 3) membership centres c_ij and dispersions σ_ij over
    ξ = (φ, θ, ψ), rad (eq. 3.16; centres = operating points, Table 3.2/3.6).
    """

    name: str
    states: np.ndarray
    centres: np.ndarray
    sigmas: np.ndarray

    @property
    def size(self) -> int:
        return self.states.shape[0]


def load_operating_points(name_or_path: str | os.PathLike) -> OperatingPoints:
    """Read ``config/ops/<name>.yaml`` (``original`` or ``uniform``) or a file path.

    Raises ``ConfigError`` naming the file and field for a missing field, rows of
    different lengths, NaN/inf or a non-positive dispersion.
    """
    f = load_fields(name_or_path, subdir="ops")
    name = f.str("ops.name")
    first = f.array("ops.phi", (None,))
    m = first.shape[0]
    if m < 1:
        raise f.error("ops.phi", "needs at least one operating point")
    states = np.zeros((m, 12))
    for key, idx in _ROWS:
        states[:, idx] = f.array(f"ops.{key}", (m,))
    sigmas = np.stack([f.array(f"ops.sigma_{j}", (m,), positive=True)
                       for j in ("phi", "theta", "psi")], axis=1)
    centres = states[:, [PHI, THETA, PSI]].copy()
    f.finish()
    return OperatingPoints(name=name, states=states, centres=centres, sigmas=sigmas)
