# Uniform operating-point set: thesis Table 3.5 (points), Table 3.6 (centres =
# the points' phi, theta, psi), sigma = 0.2 rad for every membership (section 3.6).
# Each point varies phi, theta and psi together (docs/readings.md §3).
/**:
  ros__parameters:
    ops:
      name: uniform
      phi:    [-0.523, -0.261, 0.0, 0.261, 0.523]
      dphi:   [0.562, 0.263, 0.0, 0.292, 0.585]
      theta:  [-0.523, -0.261, 0.0, 0.261, 0.523]
      dtheta: [0.527, 0.263, 0.0, 0.292, 0.585]
      psi:    [-1.047, -0.523, 0.0, 0.523, 1.047]
      dpsi:   [0.942, 0.471, 0.0, 0.428, 0.856]
      sigma_phi:   [0.2, 0.2, 0.2, 0.2, 0.2]
      sigma_theta: [0.2, 0.2, 0.2, 0.2, 0.2]
      sigma_psi:   [0.2, 0.2, 0.2, 0.2, 0.2]
