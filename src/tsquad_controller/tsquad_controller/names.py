"""The names of the library's choices, importable at no cost: the command line builds its parser
from them, and must not import what stands behind them (numpy's heavier users, scipy.signal,
matplotlib, numba: ~2 s that every ``tsquad`` command paid at start-up, ``tsquad launch`` included).

``CONTROLLERS``: the control laws the node graph flies (``controller_node``'s ``control_law``);
``OFFLINE_CONTROLLERS``: those the offline commands fly (``baselines.make_controller``), which adds
``pdc_i``, the PDC with integral action (docs/integral.md; not wired into ``controller_node`` yet);
``STUDIES``: the robustness studies (``sweep.run_study``). The plants are ``tsquad_dynamics.plant.PLANTS``.
"""

__all__ = [
    "CONTROLLERS", "STUDIES", "OFFLINE_CONTROLLERS"
]


CONTROLLERS = ("pdc", "lqr_hover", "pid")
OFFLINE_CONTROLLERS = ("pdc", "pdc_i", "lqr_hover", "pid")
STUDIES = ("robustness",)
