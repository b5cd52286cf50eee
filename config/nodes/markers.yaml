# markers_node (tsquad_formation): fleet-wide visualization_msgs/MarkerArray for RViz.
# Every parameter of the node, its range and whether it may change in flight: docs/parameters.md
/**/markers:
  ros__parameters:
    scenario: x
    rate_hz: 10.0
    trail_length: 200             # points per vehicle trail (20 s at 10 Hz)
    fleet_poses_rate_hz: 10.0     # /fleet/poses: the summary formation nodes pick their neighbours from
    thread_priority: 40           # SCHED_FIFO once flying, as the clock (40), below the control chain (50)
