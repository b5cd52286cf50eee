"""The XTypes bytes a topic announces are the same from the cache as built afresh
(standalone/xtypes_cache.py), and a second process takes them from the cache."""
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.standalone_only   # the standalone runtime's own cache

CHILD = """
import sys
from tsquad_msgs_py.idl import message_class
from tsquad_msgs_py.standalone import dds_private, xtypes_cache
XTBuilder = dds_private.xtypes_builder_class()
built = []
orig = XTBuilder.process_type
XTBuilder.process_type = classmethod(lambda cls, t: (built.append(t), orig.__func__(cls, t))[1])
out = []
for name in sys.argv[1:]:
    if name.startswith("wire:"):           # a service request / reply wrapper
        from tsquad_msgs_py.standalone.service import wire_class
        cls = wire_class(name[5:])
    else:
        cls = message_class(name)
    xtypes_cache.prime(cls)
    info, tmap = dds_private.xtypes_bytes(cls)      # no build: prime() gave it its bytes
    out.append(info.hex() + ":" + tmap.hex())
print(len(built)); print("|".join(out))
"""

TYPES = ["nav_msgs/msg/Odometry", "trajectory_msgs/msg/MultiDOFJointTrajectory", "rosgraph_msgs/msg/Clock",
         "wire:rcl_interfaces/srv/GetParameters_Request", "wire:rcl_interfaces/srv/GetParameters_Response"]


def run(cache):
    env = dict(os.environ, TSQUAD_CACHE_DIR=str(cache), TSQUAD_RUNTIME="standalone")
    p = subprocess.run([sys.executable, "-c", CHILD, *TYPES], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    n, data = p.stdout.strip().splitlines()[-2:]
    return int(n), data


def test_cached_xtypes_bytes_equal_the_built_ones(tmp_path):
    n1, first = run(tmp_path)           # empty cache: built, then stored
    assert n1 >= len(TYPES)
    assert len(list((tmp_path / "xtypes").glob("*.bin"))) == len(TYPES)
    n2, second = run(tmp_path)          # from the cache: nothing built
    assert n2 == 0
    assert second == first
    n3, off = run("off")                # no cache: built again, the same bytes
    assert n3 >= len(TYPES) and off == first


def test_a_damaged_cache_file_is_ignored_and_rewritten(tmp_path):
    _, first = run(tmp_path)
    for f in (tmp_path / "xtypes").glob("*.bin"):
        f.write_bytes(f.read_bytes()[:20])      # truncated
    n, again = run(tmp_path)
    assert n >= len(TYPES) and again == first
    _, third = run(tmp_path)
    assert third == first
