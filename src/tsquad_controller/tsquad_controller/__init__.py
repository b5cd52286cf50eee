"""tsquad_controller: the PDC-LQR controller (thesis chapter 4), its experiments and ``controller_node``.

Start with ``lqr`` (local gains, eq. 4.8-4.12) and ``pdc`` (the PDC law, eq. 4.5), then
``closed_loop`` (one control + plant step of a fleet) and ``simulate`` (a vehicle against a
reference).

* compiled paths: ``kernel`` (the closed-loop step in numba), ``sweep_kernel`` (a batch of
  robustness cases in one call);
* in the graph: ``logic`` (what the node decides, without ROS), ``controller_node`` (the shell);
* experiments: ``experiments`` (validate, step, sine), ``experiment_config``, ``references``,
  ``metrics``, ``results``, ``plots``; ``baselines`` (PID and others) and ``sweep`` (the robustness
  study, docs/robustness.md); ``names`` (the choices' names, cheap for the command line).
"""
