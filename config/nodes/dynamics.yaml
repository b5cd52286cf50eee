# dynamics_node (tsquad_dynamics). Also give it --params-file config/quadrotor.yaml.
# Every parameter of the node, its range and whether it may change in flight: docs/parameters.md
/**/dynamics:
  ros__parameters:
    plant: nonlinear              # nonlinear (eq. 3.2 + rotor saturation) or ts (eq. 3.13)
    ops: original                 # operating points of the ts plant
    physics_rate_hz: 500.0        # RK4 step 2 ms: 5 sub-steps per odom tick, command held (ZOH)
    odom_rate_hz: 100.0           # odom rate = control rate (controller runs on each odom)
    wait_for_command: true        # frozen at the initial state until the first command
    pose_rate_hz: 50.0            # pose (PoseStamped) on every other tick, the one before each formation tick
    thread_priority: 50           # SCHED_FIFO once loaded (as ros2_control's controller_manager); 0: off (docs/runtime.md)
    # lost setpoints (docs/faults.md): no command for command_timeout_s -> failsafe: hold the
    # position level for failsafe_hold_s, then descend at failsafe_descent_m_s to ground_z_m
    command_timeout_s: 0.3
    failsafe_hold_s: 5.0
    failsafe_descent_m_s: 0.3
    ground_z_m: 0.0
