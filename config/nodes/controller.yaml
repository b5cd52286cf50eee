# controller_node (tsquad_controller). Also give it --params-file config/quadrotor.yaml
# and config/controller.yaml (Q, R, min_cos_tilt: the offline simulator's gains).
# Every parameter of the node, its range and whether it may change in flight: docs/parameters.md
/**/controller:
  ros__parameters:
    ops: original                 # operating-point set (original: Table 3.1, uniform: Table 3.5)
    odom_timeout_s: 0.1           # no odometry for 10 periods: open-loop level hover thrust
    reference_timeout_s: 0.3      # no reference for 15 periods: closed-loop hover hold
    watchdog_rate_hz: 20.0
    thread_priority: 50           # SCHED_FIFO once loaded (as ros2_control's controller_manager); 0: off (docs/runtime.md)
