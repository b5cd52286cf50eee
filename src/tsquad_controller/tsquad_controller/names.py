"""The names of the library's choices, importable at no cost: the command line builds its parser
from them, and must not import what stands behind them (numpy's heavier users, scipy.signal,
matplotlib, numba: ~2 s that every ``tsquad`` command paid at start-up, ``tsquad launch`` included).

``CONTROLLERS``: the control laws (``baselines.make_controller``); ``STUDIES``: the robustness
studies (``sweep.run_study``). The plants are ``tsquad_dynamics.plant.PLANTS``.
"""

__all__ = ["CONTROLLERS", "STUDIES"]


CONTROLLERS = ("pdc", "lqr_hover", "pid")
STUDIES = ("robustness",)
