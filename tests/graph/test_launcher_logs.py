"""What the launcher reads back from node logs into metrics.json."""


def test_malformed_counts_per_topic_from_the_shutdown_diagnostic():
    from tsquad_bringup.launcher import malformed_counts
    log = ("[INFO] [1.0] [quad1.controller]: PDC-LQR with 9 local models\n"
           "[WARN] [2.0] [quad1.controller]: input diagnostics: dropped malformed samples: /quad1/odom: 12 "
           "(last: nav_msgs/msg/Odometry: field 'header.frame_id': string is not valid UTF-8 at byte 20); "
           "/quad1/reference: 3 (last: trailing junk: 9 bytes)\n")
    assert malformed_counts(log) == {"/quad1/odom": 12, "/quad1/reference": 3}
    assert malformed_counts("[INFO] [1.0] [quad1.controller]: clean run\n") == {}
