# Quadrotor physical parameters (ROS 2 params-file format; read by dynamics_node,
# controller_node and the offline simulator).  SI units.
/**:
  ros__parameters:
    quad:
      mass_kg: 0.486            # m, thesis Table 3.4
      arm_length_m: 0.225       # l, thesis Table 3.4
      Ix_kgm2: 4.856e-3         # thesis Table 3.4 (Bresciani 2008)
      Iy_kgm2: 4.856e-3         # thesis Table 3.4 (Bresciani 2008)
      Iz_kgm2: 8.801e-3         # thesis Table 3.4 (Bresciani 2008)
      thrust_factor_b: 2.923e-5 # b, N s^2/rad^2, thesis Table 3.4 (= 2.98e-6 * 9.81)
      drag_factor_d: 1.12e-6    # d, N m s^2/rad^2, thesis Table 3.4 (= 1.14e-7 * 9.81)
      # Not in the thesis: taken from the Bouabdallah/Derafa/Mokhtari backstepping
      # model family (docs/readings.md §2), whose b, d scale matches the thesis's.
      Kfax: 5.567e-4            # rotational drag, N m s^2/rad^2 (Bouabdallah/Derafa)
      Kfay: 5.567e-4            # rotational drag, N m s^2/rad^2 (Bouabdallah/Derafa)
      Kfaz: 6.354e-4            # rotational drag, N m s^2/rad^2 (Bouabdallah/Derafa)
      Kftx: 5.567e-4            # translational drag, N s/m (Bouabdallah/Derafa)
      Kfty: 5.567e-4            # translational drag, N s/m (Bouabdallah/Derafa)
      Kftz: 6.354e-4            # translational drag, N s/m (Bouabdallah/Derafa)
      Jr_kgm2: 2.8385e-5        # rotor inertia (Bouabdallah/Derafa)
      # Rotor speed limit: project choice, twice the hover speed (about 202 rad/s),
      # so that at most 4x hover thrust (about 19 N, 4 g) is available.
      omega_max_rad_s: 404.0
      g_m_s2: 9.81              # docs/readings.md §1
