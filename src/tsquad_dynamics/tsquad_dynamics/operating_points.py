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
    """M operating points with their Gaussian membership parameters (Tables 3.1-3.3, 3.5-3.6).

    Parameters
    ----------
    name : str
        The set's name (``original``: Table 3.1, nine points; ``uniform``: Table 3.5, five points).
    states : ndarray, shape (M, 12)
        Operating states (φ, φ̇, θ, θ̇, ψ, ψ̇ set; positions and velocities 0), rad, rad/s.
    centres : ndarray, shape (M, 3)
        Membership centres c_ij over ξ = (φ, θ, ψ), rad: the operating points (Table 3.2 / 3.6).
    sigmas : ndarray, shape (M, 3)
        Dispersions σ_ij over ξ, rad (Table 3.3; 0.2 for the uniform set, Table 3.6).
    """

    name: str
    states: np.ndarray
    centres: np.ndarray
    sigmas: np.ndarray

    @property
    def size(self) -> int:
        """Number of operating points M."""
        return self.states.shape[0]


def load_operating_points(name_or_path: str | os.PathLike) -> OperatingPoints:
    """Read an operating-point set from ``config/ops/<name>.yaml`` or a file path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        ``original`` or ``uniform`` (a file of ``config/ops``), or the path of such a file.

    Returns
    -------
    OperatingPoints
        The points; the centres are the points' (φ, θ, ψ).

    Raises
    ------
    ConfigError
        Naming the file and field, for a missing field, rows of different lengths, NaN/inf or a
        non-positive dispersion.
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
