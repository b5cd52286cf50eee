# Original operating-point set: thesis Table 3.1 (points), Table 3.2 (centres),
# Table 3.3 (dispersions). Columns are the 9 local models; rad and rad/s.
# Table 3.2's c_{3,9} = 1.407 is a typo for 1.047 (op. 9's psi; docs/readings.md §3),
# so the centres are the operating points' (phi, theta, psi) and are not repeated here.
/**:
  ros__parameters:
    ops:
      name: original
      phi:    [-0.523, 0.0, 0.523, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      dphi:   [0.562, 0.0, 0.583, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      theta:  [0.0, 0.0, 0.0, -0.523, 0.0, 0.523, 0.0, 0.0, 0.0]
      dtheta: [0.0, 0.0, 0.0, 0.527, 0.0, 0.585, 0.0, 0.0, 0.0]
      psi:    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.047, 0.0, 1.047]
      dpsi:   [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.942, 0.0, 0.856]
      # Table 3.3: rows j = phi, theta, psi; columns i = model 1..9.
      sigma_phi:   [0.2424, 0.5236, 0.2769, 0.3534, 0.4597, 0.1745, 0.3563, 0.1745, 0.2638]
      sigma_theta: [0.3260, 0.5231, 0.5236, 0.5236, 0.1745, 0.5236, 0.4031, 0.5236, 0.1745]
      sigma_psi:   [0.1745, 0.1745, 0.2462, 0.2643, 0.5236, 0.1745, 0.1855, 0.5236, 0.1814]
