"""tsquad_msgs_py: messages, numpy conversions and the dual runtime (rclpy / standalone).

Import what you need::

    from tsquad_msgs_py import runtime as rt
    from tsquad_msgs_py.msg import Odometry, WrenchStamped
    from tsquad_msgs_py import convert
"""
import os as _os

#: The packaged loopback-only Cyclone DDS configuration.
LOOPBACK_CONFIG = _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "cyclonedds_loopback.xml")

__all__ = ["LOOPBACK_CONFIG"]
