# formation_node (tsquad_formation), one per follower; set index:=i per follower.
# Every parameter of the node, its range and whether it may change in flight: docs/parameters.md
/**/formation:
  ros__parameters:
    scenario: x
    rate_hz: 50.0                 # offset law + reference (the offline 1 kHz sim uses the scenario's 100 Hz)
    leader_namespace: /quad0
    namespace_prefix: /quad
    odom_timeout_s: 0.2
    # delay on the formation inputs (docs/delay.md): none = the law as printed, on the newest
    # inputs as they arrive; predict = each input moved from its stamp to the tick's time
    # (leader odometry: velocity + acceleration of its two newest; leader reference: velocity,
    # acceleration, jerk of its two newest; neighbour pose: secant velocity of its two newest)
    delay_compensation: none
    # faults (docs/faults.md, tsquad_formation.membership)
    neighbour_timeout_s: 1.0      # a follower not heard for this long is no longer a member
    on_dropout: respace           # respace: d = 2R sin(pi/m) for the m members left; keep: hold the full fleet's d
    keep_clear_m: 1.5             # repulsion range around a silent follower's last known position
    keep_clear_s: 20.0            # ... for this long after it was last heard
    leader_timeout_s: 2.0         # leader lost: formation around its last state this long, then hold position
