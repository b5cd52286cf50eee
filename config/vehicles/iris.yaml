# A 1.5 kg X-frame quadrotor: the 3DR Iris of PX4's SITL Gazebo model (PX4/sitl_gazebo,
# models/iris/iris.sdf.jinja): m = 1.5 kg, J = diag(0.029125, 0.029125, 0.055225) kg m^2, motors at
# (+-0.13, +-0.22) m (arm 0.2555 m), motorConstant 5.84e-6 N s^2/rad^2, momentConstant 0.06 m,
# maxRotVelocity 1100 rad/s, rotorDragCoefficient 1.75e-4 N s/m per rad/s, rotor link izz 1.67604e-4.
# An X frame with Ix = Iy is, as a rigid body, the "+" layout of eq. 3.3 with the body x axis through
# motor 1 (the nose 45 deg off it; nothing here uses the nose).
/**:
  ros__parameters:
    quad:
      mass_kg: 1.5
      arm_length_m: 0.2555
      Ix_kgm2: 0.029125
      Iy_kgm2: 0.029125
      Iz_kgm2: 0.055225
      thrust_factor_b: 5.84e-6
      # yaw moment per rotor l d w^2 (docs/readings.md §2): momentConstant 0.06 m -> d = 0.06 b / l
      drag_factor_d: 1.3714e-6
      Kfax: 0.0
      Kfay: 0.0
      Kfaz: 0.0
      # rotor drag 1.75e-4 N s/m per rad/s x 4 rotors at the hover speed 794 rad/s; in-plane only
      Kftx: 0.5556
      Kfty: 0.5556
      Kftz: 0.0
      Jr_kgm2: 1.67604e-4
      omega_max_rad_s: 1100.0
      g_m_s2: 9.81
    vehicle:
      gear_height_m: 0.1
      foot_radius_m: 0.01
      reference: "PX4 sitl_gazebo iris.sdf.jinja (3DR Iris)"
