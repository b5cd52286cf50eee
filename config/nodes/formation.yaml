# formation_node (tsquad_formation), one per follower; set index:=i per follower.
/**/formation:
  ros__parameters:
    scenario: x
    rate_hz: 50.0                 # offset law + reference (the offline 1 kHz sim uses the scenario's 100 Hz)
    leader_namespace: /quad0
    namespace_prefix: /quad
    odom_timeout_s: 0.2
