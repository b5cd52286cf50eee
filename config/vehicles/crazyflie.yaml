# Crazyflie 2.1-class micro quadrotor (about 30 g). ROS 2 params-file format, read like
# config/quadrotor.yaml (tsquad_dynamics.vehicles): `tsquad step --vehicle crazyflie`.
# Mass, inertia, arm and torque/thrust ratio: J. Förster, "System Identification of the Crazyflie 2.0
# Nano Quadrocopter", ETH Zurich, 2015, the numbers Crazyswarm2's simulator uses (m = 0.034 kg,
# J = diag(16.571710, 16.655602, 29.261652)e-6 kg m^2, arm 0.046 m, torque/thrust 0.006 m).
# The Crazyflie is an X frame; with Ix ~ Iy its rigid body is the "+" layout of eq. 3.3 with the body
# x axis through motor 1 (the nose is 45 deg off it, which nothing here uses).
/**:
  ros__parameters:
    quad:
      mass_kg: 0.034
      arm_length_m: 0.046
      Ix_kgm2: 16.571710e-6
      Iy_kgm2: 16.655602e-6
      Iz_kgm2: 29.261652e-6
      # thrust factor: Förster's k_f = 3.16e-10 N/rpm^2 = 2.88e-8 N s^2/rad^2
      thrust_factor_b: 2.88e-8
      # tsquad's yaw moment per rotor is l d w^2 (docs/readings.md §2, psi'' = (l/Iz) u4), so the
      # torque/thrust ratio 0.006 m gives d = 0.006 b / l = 3.7565e-9
      drag_factor_d: 3.7565e-9
      # rotational drag not identified: 0
      Kfax: 0.0
      Kfay: 0.0
      Kfaz: 0.0
      # Förster's body drag K_aero = diag(9.1785, 9.1785, 10.311)e-7 N s/m per rad/s of the rotor-speed
      # sum, at the hover sum 4 x 1702 rad/s
      Kftx: 6.25e-3
      Kfty: 6.25e-3
      Kftz: 7.02e-3
      # rotor inertia not identified: the gyroscopic term left out
      Jr_kgm2: 0.0
      # project choice: 1.5 x the hover speed (1702 rad/s), 2.25 x hover thrust
      omega_max_rad_s: 2553.0
      g_m_s2: 9.81
    vehicle:
      gear_height_m: 0.02
      foot_radius_m: 0.003
      # its manoeuvres at a quarter of the thesis vehicle's: step to (0.75, 1, 1.25) m, R = 0.375 m
      step_scale: 0.25
      formation_radius_m: 0.375
      reference: "Foerster 2015 (ETH), as in Crazyswarm2's simulator"
