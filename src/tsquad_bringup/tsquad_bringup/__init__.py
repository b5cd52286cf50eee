"""tsquad_bringup: the fleet as a node graph, and the ``tsquad`` command.

Start with ``launcher`` (``tsquad launch``: ``run_launch(LaunchOptions(...))``), which puts the
three parts below together; the graph run never imports the other two (``scripts/check_layers.py``).

* ``graph``  the graph run: the fleet description (``graph.fleet``, also read by
  launch/formation.launch.py), ``prepare``, the stages, the launcher's monitor and recorder, the
  offline simulation of the graph (``graph.metrics``), the lock-step clock's rules (``graph.lockstep``);
* ``net``    where the nodes run and on which clock: hosts, network namespaces, impaired links,
  the wall-clock flight (docs/network.md);
* ``faults`` fault specs, the supervisor that applies them and respawns nodes, their figures
  (docs/faults.md);
* ``cli``    the ``tsquad`` command, one module per subcommand;
* ``clock_node``, ``composed_node``: the package's node shells (the lock-step /clock; several
  nodes in one process).
"""
