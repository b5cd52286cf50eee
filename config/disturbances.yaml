# Disturbances and uncertainty of the flown vehicle (issue 11, docs/robustness.md).
# Everything is off by default: with this file as shipped, every experiment flies exactly
# as without it. `tsquad formation --wind moderate` / `tsquad step --wind FILE` turn wind
# on; `tsquad sweep --study robustness` reads the sweep.* section.
/**:
  ros__parameters:
    wind:
      enabled: false
      mean_m_s: [0.0, 0.0, 0.0]     # mean wind, world frame ENU, m/s
      # MIL-F-8785C low altitude: W20 = wind speed at 20 ft; light 7.72 (15 kt),
      # moderate 15.43 (30 kt), severe 23.15 (45 kt) m/s. sigma_w = 0.1 W20.
      w20_m_s: 0.0
      altitude_m: 5.0               # height the Dryden scales are taken at (>= 10 ft used)
      min_airspeed_m_s: 5.0         # advection speed V of the frozen field when the mean wind is slower
      rate_hz: 100.0                # turbulence samples (held in between)
      seed: 0
      correlation: shared           # formation: shared (one field, all vehicles) | independent
      # discrete 1-cosine gusts (MIL-F-8785C 3.7.4), one entry per gust:
      gust_start_s: []
      gust_length_m: []             # total length 2 d_m, m
      gust_amplitude_m_s: []        # flat list, 3 per gust (world x, y, z peak), m/s
    drag:
      # force = -K_w (v - v_wind) per world axis. rotor: K_w below (rotor-drag size; a
      # project choice, not identified for this vehicle). model: K_w = Kft of quadrotor.yaml
      # (5.6e-4 N s/m, so wind has almost no effect).
      model: rotor
      coefficients_N_s_m: [0.25, 0.25, 0.25]
    errors:                         # flown = design * (1 + e)
      mass: 0.0
      inertia: 0.0
      arm_length: 0.0
      thrust_factor: 0.0
      drag_factor: 0.0
    odometry:
      # state order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz), rad, rad/s, m, m/s
      sigma: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      rate_hz: 100.0
      seed: 0
    actuator:
      motor_lag_s: 0.0              # first-order lag of each squared rotor speed, s
      delay_s: 0.0                  # control (transport) delay, s (rounded to physics steps)
    sweep:
      robustness:
        seed: 11
        duration_s: 10.0            # step case; the sine runs its config/experiments.yaml duration
        mass_errors: [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
        w20_m_s: [0.0, 3.858, 7.717, 11.575, 15.433]   # 0 .. moderate (30 kt)
        seeds_per_cell: 24
        # nuisances drawn per case, uniform in +- range
        inertia_range: 0.1
        arm_length_range: 0.0
        thrust_factor_range: 0.05
        drag_factor_range: 0.1
        mean_wind_m_s: [0.0, 0.0, 0.0]
        odometry_sigma: [0.0035, 0.0087, 0.0035, 0.0087, 0.0087, 0.0087, 0.01, 0.02, 0.01, 0.02, 0.01, 0.02]
        odometry_bias: [0.0035, 0.0, 0.0035, 0.0, 0.0087, 0.0, 0.01, 0.0, 0.01, 0.0, 0.01, 0.0]
        motor_lag_s: 0.02
        delay_s: 0.005
        # success: finite, tilt < max_tilt_deg, |position error| <= band from after_s to the end
        success_band_m: 0.3
        success_after_s: 5.0
        max_tilt_deg: 80.0
        # the largest mass error each controller still stabilises (no wind, no noise)
        stability_mass_errors: [-0.8, -0.7, -0.6, -0.5, -0.4, -0.3, 0.0, 0.3, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5]
