"""Project-wide test settings: DDS never leaves this machine, and a run has its own domain.

Every test process, and every child it starts, uses the loopback-only Cyclone DDS
configuration shipped with tsquad_msgs_py (interface lo, no multicast, peer 127.0.0.1),
whatever CYCLONEDDS_URI the calling shell had.

The ROS_DOMAIN_ID: ``tsquad_msgs_py.domain.claim_into_environment`` takes the lowest domain in
1..200 whose lock file it can flock (held until this pytest process exits, however it exits)
and exports it, so every node process a test starts inherits it. Two test runs at once (two
engineers, CI and a benchmark) never share a domain, and a lone run always gets domain 1.
"""
import os
from pathlib import Path

import pytest

from tsquad_msgs_py.domain import claim_into_environment

_LOOPBACK = (Path(__file__).resolve().parents[1] / "src" / "tsquad_msgs_py" / "tsquad_msgs_py"
             / "cyclonedds_loopback.xml")
os.environ["CYCLONEDDS_URI"] = "file://" + str(_LOOPBACK)
os.environ.setdefault("MPLBACKEND", "Agg")
DOMAIN = claim_into_environment(1, 200)


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={DOMAIN} (claimed by lock file for this run)"


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "long_flight: a multi-process flight of many seconds (netns hosts, faults, live retuning, "
        "the launcher's Ctrl-C, SIGKILL and failing-node flights); "
        "TSQUAD_SKIP_LONG_FLIGHTS=1 skips them (.ci/run runs them once, under the default Python)")
    config.addinivalue_line(
        "markers", "long_sim: an in-process simulation of many seconds (on this 2-core VM > 8 s) that checks "
        "physics, not the interpreter: the compiled-against-numpy tests stay unmarked; "
        "TSQUAD_SKIP_LONG_SIMS=1 skips them (.ci/run runs them once, under the default Python)")
    config.addinivalue_line(
        "markers", "standalone_only: runs the standalone runtime (or none) whatever TSQUAD_TEST_RUNTIME "
        "names; the rclpy run (TSQUAD_TEST_RUNTIME=rclpy, CI's ROS 2 stage) skips it")


def pytest_collection_modifyitems(config, items):
    if os.environ.get("TSQUAD_TEST_RUNTIME", "") == "rclpy":
        same = pytest.mark.skip(reason="runs the standalone runtime (or none) whatever the runtime under test: "
                                "the standalone run covers it")
        for item in items:
            if "standalone_only" in item.keywords:
                item.add_marker(same)
    for env, marker, what in (("TSQUAD_SKIP_LONG_FLIGHTS", "long_flight", "long flight"),
                              ("TSQUAD_SKIP_LONG_SIMS", "long_sim", "long simulation")):
        if os.environ.get(env, "") not in ("", "0"):
            skip = pytest.mark.skip(reason=f"{what}: run once per CI, under the default Python ({env} is set)")
            for item in items:
                if marker in item.keywords:
                    item.add_marker(skip)
