"""tsquad_dynamics: the quadrotor (thesis chapter 3) and its node, ``dynamics_node``.

Start with ``model`` (the nonlinear model, eq. 3.2-3.3) and ``params`` (Table 3.4), then
``linearize`` (eq. 3.7-3.9), ``operating_points`` (Tables 3.1-3.3, 3.5-3.6) and ``ts_model`` (the
Takagi-Sugeno model, eq. 3.13-3.17); ``validate`` is the PRBS comparison of section 3.5.

* integration: ``integrate`` (fixed-step RK4), ``compiled`` / ``compiled_jit`` (eq. 3.2 in numba);
* the vehicle in the graph: ``plant`` (command held over a tick), ``failsafe`` (lost setpoints),
  ``state_record`` (the ground-truth record), ``dynamics_node`` (the ROS shell);
* what the flown vehicle meets: ``disturbances`` (the one reader of config/disturbances.yaml),
  ``wind`` (mean wind, Dryden turbulence, gusts), ``uncertainty`` (parameter and sensor errors).

Nothing here below the node shell imports ROS (``scripts/check_layers.py``).
"""
