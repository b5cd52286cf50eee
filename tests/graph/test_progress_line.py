"""The launcher's progress line: its extra text is built only when the line is shown, from the newest
odometry of each vehicle (the monitor keeps it as samples arrive; a max() over every stamp grew with
the flight and was recomputed at every turn of the launcher's loop)."""
import io


def _odom(M, k, t_s, x):
    m = M.Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(round(t_s * 1e9)), 1_000_000_000)
    m.pose.pose.position.x, m.pose.pose.orientation.w = float(x), 1.0
    return m


def test_status_reads_the_newest_odometry_and_is_built_only_when_shown(rt_args):
    rt_args()
    from tsquad_bringup.graph.monitor import GraphMonitor
    from tsquad_bringup.graph.progress import Progress
    from tsquad_msgs_py import msg as M
    from tsquad_msgs_py.codec import stamped_values
    values = stamped_values("nav_msgs/msg/Odometry")     # what the monitor reads from an odometry
    mon = GraphMonitor(3)
    for t, xs in ((0.02, (0.0, 1.0, 2.0)), (0.01, (5.0, 5.0, 5.0)), (0.03, (1.0, 2.5, 4.0))):
        for k, x in enumerate(xs):
            mon._odom_read(k, values(_odom(M, k, t, x)))     # arrival order is not stamp order
    assert mon.last_odom == [30_000_000] * 3
    # at t = 0.03 s: the leader at x = 1, followers 1.5 m and 3 m from it
    assert mon.status().endswith("follower distance 1.50-3.00 m")
    assert "leader at (1.00, 0.00, 0.00) m" in mon.status()
    calls = []
    out = io.StringIO()
    prog = Progress(10.0, out)

    def extra():
        calls.append(1)
        return mon.status()

    prog.show(1.0, 1.0, extra)                      # shown: the first line
    prog.show(1.01, 1.0, extra)                     # within the 2 s of a non-tty: not shown, not built
    assert len(calls) == 1 and out.getvalue().count("\n") == 1 and "1.50-3.00 m" in out.getvalue()
    mon.destroy_node()
