"""Graph tests: loopback-only Cyclone DDS and the run's own ROS_DOMAIN_ID (tests/conftest.py;
children inherit both), standalone runtime unless TSQUAD_TEST_RUNTIME says otherwise."""
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from tsquad_msgs_py import LOOPBACK_CONFIG  # noqa: E402

os.environ["CYCLONEDDS_URI"] = "file://" + LOOPBACK_CONFIG
os.environ["TSQUAD_RUNTIME"] = os.environ.get("TSQUAD_TEST_RUNTIME", "standalone")


@pytest.fixture
def rt_args():
    """rt.init with extra --ros-args; yields the runtime module, shuts down after."""
    from tsquad_msgs_py import runtime
    started = []

    def start(*ros_args):
        runtime.init(["test", "--ros-args", *ros_args] if ros_args else ["test"])
        started.append(True)
        return runtime

    yield start
    if started:
        runtime.shutdown()
        # the test's nodes sit in reference cycles: finalize them now, so their DDS endpoints do
        # not linger into the next test's graph (rclpy counts them until they are collected)
        import gc
        gc.collect()
