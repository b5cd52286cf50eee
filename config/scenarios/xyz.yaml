# Thesis section 5.4.1 c / 5.4.2 c: leader moves along x-y-z. Leader (1,0,2), followers as in the thesis (3-D polygon).
/**:
  ros__parameters:
    name: xyz
    # --- fleet and geometry (thesis section 5.4): n = 3, R = 1.5 m -> d = 2R sin(pi/3) = 2.598 m
    followers: 3
    radius_m: 1.5
    # sensing range D (not given in the thesis): 3.0 m, d plus ~15 %; with D >= d it only
    # sets who is searched for -- the repulsion vanishes beyond d anyway.
    sensing_range_m: 3.0
    # --- potential-field gains (not given). tau*k_att = 1 would place the setpoint exactly on
    # the circle, tau*k_rep = 1 would move a too-close pair the whole shortfall apart; tau = 2
    # doubles both (the LQR lag eats about half of each move): measured, tau = 1 leaves a
    # too-far pair 20 cm off after 20 s, tau = 3 raises the ripple 4x; tau = 2 is between.
    k_att: 1.0
    k_rep: 1.0
    tau: 2.0
    # setpoint step limit: |tau F| is clipped to 0.5 m, so a far-away start is never
    # commanded more than 0.5 m away from where it is (LQR tilt stays moderate).
    max_setpoint_step_m: 0.5
    # eq. 5.13 puts psi into P (adds radians to metres): off, as docs/readings.md §5 says.
    use_yaw_in_potential: false
    # free: followers take any plane through the leader (the thesis 3-D polygon, n = 3)
    formation_plane: free
    # followers' feed-forward: "reference" = r_i = r_0(t) + o_i (the leader's published
    # reference, position and velocity); "state" = eq. 5.3 literally, x_0(t) + o_i.
    # Measured (docs/formation.md): "state" leaves 4-6 cm radial RMS while the leader
    # moves (the followers' LQR lag accumulates in the offset); "reference" gives < 1 cm.
    follower_feedforward: reference
    # offset law at 100 Hz (physics and control at 1 kHz), recording at 50 Hz
    formation_rate_hz: 100.0
    record_rate_hz: 50.0
    followers_start_m: [2.2, 0.8, 1.8,  -0.3, 0.7, 2.1,  1.0, -1.5, 1.7]
    leader:
      start_m: [1.0, 0.0, 2.0]
      yaw_rad: 0.0
      trajectory: waypoints
      # 5 s initial hover (thesis: "first set to their initial hovering positions"), then per
      # waypoint a 3 s minimum-jerk (quintic) transition and a 2 s dwell (not given in the thesis).
      hover_s: 5.0
      transition_s: 3.0
      dwell_s: 2.0
      waypoints_m: [2.0, 1.0, 3.0,  3.0, 2.0, 4.0,  4.0, 3.0, 5.0,  5.0, 4.0, 6.0,  6.0, 5.0, 7.0,  7.0, 6.0, 8.0]
