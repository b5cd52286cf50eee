"""The graph run: everything ``tsquad launch`` does on the lock-step clock, apart from hosts and faults.

Read in the order a launch runs: ``flight`` (``LaunchOptions``, ``Flight``, the exit codes),
``prepare`` (runtime, scenario, node list: a ``Flight``), ``processes`` (the node processes),
``stages`` (spawn, discover, fly, drain), ``collect`` (metrics.json). ``hooks`` says what the run
asks of the hosts and the fault supervisor, which it is handed and never imports.

* ``fleet``      the fleet description: every node process, for ``tsquad launch`` and ``ros2 launch``;
* ``monitor``    the launcher's own node (discovery, progress, records); ``recorder`` (MCAP);
* ``metrics``    the offline simulation of the graph and ``agreement``; ``gain_cache`` (the LQR
  gains designed once); ``lockstep`` (whom the clock waits for); ``progress`` (the progress line).
"""
