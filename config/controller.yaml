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
