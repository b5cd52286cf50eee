# PDC-LQR controller (thesis ch. 4). The thesis does not give Q and R: these are the
# project's choice (Bryson-style: 1/max_error^2), tuned so the default step
# (3, 4, 5) m, 60 deg settles in under 5 s on the nonlinear plant (docs/readings.md §4).
/**:
  ros__parameters:
    controller:
      # Q diagonal in state order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz)
      Q_diag: [10.0, 0.5, 10.0, 0.5, 50.0, 1.0, 6.0, 5.0, 6.0, 5.0, 6.0, 5.0]
      # R diagonal for (u1 [N], u2 [N], u3 [N], u4 [N m])
      R_diag: [1.0, 2.0, 2.0, 1000.0]
      # lower bound of cos(phi) cos(theta) in the thrust feed-forward
      min_cos_tilt: 0.2
      rate_hz: 1000.0
      # false: eq. 4.5 as printed. Its gains are designed at the models' yaws (0 and
      # +-60 deg for the original set), and at headings outside that range (e.g. 90-180 deg)
      # the blended loop is unstable. true (beyond the thesis): each K_i gets the
      # horizontal position/velocity errors rotated by (psi_i - psi), stable at any heading.
      heading_frame: false
      # pdc_i: PDC-LQR with integral action (beyond the thesis, docs/integral.md; --controller pdc_i).
      # LQR on each local model's augmented (A_i, B_i) with the integrals of the x, y, z, psi
      # errors as four more states; `pdc` above stays the thesis's law. Chosen on the robustness
      # sweep's cases (docs/integral.md section 3): the thesis step in moderate turbulence inside
      # 10 cm by 5 s, +-30 % mass x turbulence, still-air settling and tilt.
      integral:
        # weights of the 12 states in the augmented design (state order as Q_diag) and of u1..u4
        state_Q_diag: [1.0, 0.5, 1.0, 0.5, 50.0, 1.0, 60.0, 20.0, 60.0, 20.0, 60.0, 20.0]
        R_diag: [1.0, 10.0, 10.0, 1000.0]
        # weights of the integral states (int e_x, int e_y, int e_z in m s; int e_psi in rad s)
        Q_diag: [10000.0, 10000.0, 20000.0, 10.0]
        # the feedback sees the position error scaled down to this length (the linear design's
        # region): a far reference is approached at about (K_x / K_v) * 0.5 m ~ 1.8 m/s
        error_limit_m: 0.5
        # anti-windup: no integration while the position error is longer than zone_m or while a
        # rotor of the command saturates; each integrated error clipped to +-input_limit (m, rad)
        zone_m: 0.3
        input_limit: [0.2, 0.2, 0.2, 0.2]
        # clamp of each integral state (m s, rad s), a bound for faults, not hit in the sweep: at
        # hover 0.2 m s is twice what a 2.3 N steady horizontal force (26 deg of tilt) needs, 0.15 m s
        # is 21 N of thrust through K_q,z (beyond the rotors' whole surplus of 3 m g = 14.3 N)
        limit: [0.2, 0.2, 0.15, 1.0]
        # horizontal errors and integrals rotated into each local model's yaw (as heading_frame
        # above): without it the blend of these gains loses the 60 deg step
        heading_frame: true
