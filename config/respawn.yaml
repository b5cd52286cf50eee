# Respawn policy of the fleet's nodes (launch_ros names: respawn, respawn_delay [s]), read by
# the fleet description (tsquad_bringup.graph.fleet) for `tsquad launch` and launch/formation.launch.py.
# ROS 2 params-file format so sections match nodes as rcl does (/quad2/controller overrides
# /**/controller); these are launch settings, never passed to the nodes. docs/faults.md.
# respawn_delay: `tsquad launch` on the lock-step clock counts it in sim seconds and holds the
# clock while the new process starts, so it stands for the node's start-up on the vehicle;
# ros2 launch counts wall seconds, and start-up comes on top (launch_ros semantics).
/**/dynamics:
  ros__parameters:
    respawn: false          # the vehicle itself: a dead plant is a vehicle gone (restart:quadK brings it back)
    respawn_delay: 0.0
/**/controller:
  ros__parameters:
    respawn: true           # back after ~1 s (its start-up); the plant's failsafe holds meanwhile
    respawn_delay: 1.0
/**/formation:
  ros__parameters:
    respawn: true           # the controller holds hover until it is back; it rejoins its place on the ring
    respawn_delay: 1.0
/**/leader:
  ros__parameters:
    respawn: false          # a leader that vanishes stays gone until restart:quad0/leader (docs/faults.md)
    respawn_delay: 0.0
/**/markers:
  ros__parameters:
    respawn: true           # visualisation only
    respawn_delay: 1.0
