"""Project-wide test settings: DDS never leaves this machine.

Every test process, and every child it starts, uses the loopback-only Cyclone DDS
configuration shipped with tsquad_msgs_py (interface lo, no multicast, peer 127.0.0.1),
whatever CYCLONEDDS_URI the calling shell had.
"""
import os
from pathlib import Path

_LOOPBACK = (Path(__file__).resolve().parents[1] / "src" / "tsquad_msgs_py" / "tsquad_msgs_py"
             / "cyclonedds_loopback.xml")
os.environ["CYCLONEDDS_URI"] = "file://" + str(_LOOPBACK)
os.environ.setdefault("MPLBACKEND", "Agg")
