"""Two runs never share a ROS_DOMAIN_ID: the lock-file claim (tsquad_msgs_py.domain)."""
import os
import subprocess
import sys

import pytest

from tsquad_msgs_py.domain import claim_domain

pytestmark = pytest.mark.standalone_only   # no runtime in it


def test_a_second_process_gets_the_next_free_domain_and_the_lock_dies_with_its_holder():
    mine = int(os.environ["ROS_DOMAIN_ID"])          # claimed by tests/conftest.py for this run
    assert claim_domain(mine, mine) == mine           # ours already: same answer, no second lock
    code = ("import sys; from tsquad_msgs_py.domain import claim_domain; "
            f"print(claim_domain({mine}, {mine} + 50)); sys.stdout.flush(); sys.stdin.read()")
    holder = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        other = int(holder.stdout.readline())
        assert other > mine                           # ours is held: the other run skips it
        probe = subprocess.run([sys.executable, "-c", f"from tsquad_msgs_py.domain import claim_domain; "
                                f"print(claim_domain({other}, {other} + 50))"], capture_output=True, text=True)
        assert int(probe.stdout) > other              # the holder's is taken while it lives
    finally:
        holder.kill()
        holder.wait()
    freed = subprocess.run([sys.executable, "-c", f"from tsquad_msgs_py.domain import claim_domain; "
                            f"print(claim_domain({other}, {other} + 50))"], capture_output=True, text=True)
    assert int(freed.stdout) == other                 # SIGKILL released it
