"""Design a fleet's LQR gains once, before its nodes start (docs/performance.md, start-up).

Every ``controller_node`` designs its local gains (eq. 4.11) with python-control, or loads them
from the gain cache (``tsquad_controller.lqr``, keyed by the design's arrays). On a machine
whose cache does not yet hold a configuration (a fresh clone, new weights, another operating-point
set), every controller of the fleet imports python-control and designs the same gains at once: a
16-vehicle default-layout graph took 114 s to come up on 2 cores instead of 11 s, and a larger fleet
misses the launcher's discovery timeout. The launcher, and the ROS 2 launch file, call
:func:`warm_gain_cache` first: it builds each vehicle's controller from the parameters its node will be
given (``graph.metrics.vehicle_controllers``, the offline twin's reader, equal configurations
once), which designs and stores what is missing; the nodes then load it.
"""
from __future__ import annotations

from pathlib import Path


def _cached(d: Path | None) -> set:
    return set(d.glob("*.npz")) if d is not None and d.is_dir() else set()


def warm_gain_cache(sc, ops: str, specs) -> list[Path]:
    """Design (and store) the gains of every distinct controller configuration of the fleet
    ``specs`` (``fleet.fleet_nodes`` of scenario ``sc``, operating points ``ops``) that the gain
    cache lacks; the cache files written. Nothing when caching is off (``TSQUAD_CACHE_DIR=off``).

    A configuration that cannot be built (a bad parameter, weights with no stabilising design) is
    skipped and left to its node, which refuses it naming the parameter, as without this warm-up."""
    from tsquad_controller.lqr import cache_dir

    from .metrics import vehicle_controllers

    d = cache_dir()
    if d is None:
        return []
    before = _cached(d)
    vehicle_controllers(sc, ops, specs, skip_bad=True)
    return sorted(_cached(d) - before)
