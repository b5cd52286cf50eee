"""Live retuning of a flying graph (lock-step clock): one set_parameters call on /quad1/formation
(what `ros2 param set /quad1/formation radius_m 2.0` sends) re-shapes the whole formation."""
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import spin_until

pytestmark = [pytest.mark.standalone_only, pytest.mark.long_flight]   # the standalone runtime pinned

DURATION, T_SET, R_NEW = 18.0, 5.0, 2.0


@pytest.mark.timeout(300)
def test_radius_change_reshapes_the_formation_within_5_s_without_collision(tmp_path, rt_args):
    out = tmp_path / "out"
    launcher = subprocess.Popen([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x",
                                 "--duration", str(DURATION), "--runtime", "standalone", "--out", str(out),
                                 "--composition", "none"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                env=dict(os.environ, TSQUAD_RUNTIME="standalone"))
    try:
        rt = rt_args()
        from tsquad_msgs_py import msg as M
        from tsquad_msgs_py import srv
        node = rt.Node("retuner")
        sim = {"t": -1.0}
        node.create_subscription(M.Clock, "/clock", lambda m: sim.update(t=m.clock.sec + m.clock.nanosec * 1e-9), 10)
        cli = node.create_client(srv.SetParameters, "/quad1/formation/set_parameters")
        ex = rt.SingleThreadedExecutor()
        ex.add_node(node)
        assert cli.wait_for_service(timeout_sec=120.0), "formation node never offered set_parameters"
        assert spin_until(ex, lambda: sim["t"] >= T_SET, timeout=180), f"sim time stuck at {sim['t']}"
        t_set = sim["t"]
        req = srv.SetParameters.Request()
        req.parameters = [M.Parameter(name="radius_m", value=M.ParameterValue(type=3, double_value=R_NEW))]
        fut = cli.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=30.0)
        assert fut.done() and fut.result().results[0].successful, fut.result()
        # a refused value names the parameter and leaves the formation alone
        req.parameters = [M.Parameter(name="radius_m", value=M.ParameterValue(type=3, double_value=-1.0))]
        fut = cli.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=30.0)
        res = fut.result().results[0]
        assert not res.successful and "radius_m" in res.reason
        node.destroy_node()
    finally:
        rc = launcher.wait(timeout=240)
    assert rc == 0, launcher.stderr.read()[-3000:]
    data = np.genfromtxt(out / "trajectories.csv", delimiter=",", names=True)
    t = np.unique(data["t_s"])
    pos = np.stack([np.column_stack([data[a][data["vehicle"] == v] for a in ("x_m", "y_m", "z_m")])
                    for v in range(4)], axis=1)                    # (T, 4, 3)
    radial = np.linalg.norm(pos[:, 1:] - pos[:, :1], axis=2)        # followers' distance to the leader
    after = t >= t_set + 5.0
    assert after.any()
    # every follower — also quad2 and quad3, which heard it on /parameter_events — is on the new circle
    assert np.abs(radial[after] - R_NEW).max() < 0.05, np.abs(radial[after] - R_NEW).max(axis=0)
    before = (t > 2.0) & (t < t_set)
    assert np.abs(radial[before] - 1.5).max() < 0.05                 # and was on the old one before
    pair = [np.linalg.norm(pos[:, i] - pos[:, j], axis=1) for i in range(4) for j in range(i + 1, 4)]
    assert min(p.min() for p in pair) >= 0.5 * min(1.5, 2 * 1.5 * np.sin(np.pi / 3))   # no collision
    logs = "".join((out / "logs" / f"quad{k}_formation.log").read_text() for k in (1, 2, 3))
    assert logs.count("formation re-shaped: R = 2 m") == 3
