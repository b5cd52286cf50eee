"""Every test (and every child process) uses the loopback-only Cyclone DDS configuration
and the run's own ROS_DOMAIN_ID (claimed in tests/conftest.py; 1..200 stays inside the
port range for 120 participant indices), so nothing leaves the machine and
concurrent test runs of other engineers do not see each other."""
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from tsquad_msgs_py import LOOPBACK_CONFIG  # noqa: E402

os.environ["CYCLONEDDS_URI"] = "file://" + LOOPBACK_CONFIG
os.environ["TSQUAD_RUNTIME"] = os.environ.get("TSQUAD_TEST_RUNTIME", "standalone")
os.environ["PYTHONPATH"] = HERE + os.pathsep + os.environ.get("PYTHONPATH", "")


@pytest.fixture
def rt():
    from tsquad_msgs_py import runtime
    runtime.init([])
    yield runtime
    runtime.shutdown()
