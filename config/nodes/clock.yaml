# clock_node (tsquad_bringup): owner of /clock for the simulated fleet.
# Every parameter of the node, its range and whether it may change in flight: docs/parameters.md
/**/clock:
  ros__parameters:
    rate_hz: 100.0                # sim-time step = control period (10 ms)
    real_time_factor: 1.0         # 0: as fast as the graph can go
    lockstep: true                # next step only when every cmd_wrench answered
    lockstep_timeout_s: 1.0       # wall time; a step later than this is counted (late_clock_steps) and advanced
    first_step_timeout_s: 40.0    # wall time for the first step: plants and controllers load compiled code first
    thread_priority: 40           # SCHED_FIFO from the first step, below the plants and controllers (50: docs/runtime.md); 0: off
