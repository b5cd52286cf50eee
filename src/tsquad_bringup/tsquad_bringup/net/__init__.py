"""Where the nodes of a launch run and on which clock: ``--hosts``, ``--clock``, ``--link``, ``--partition``.

Start with ``hosts`` (``attach`` and ``NetSession``, the launcher's hook for hosts and clock;
docs/network.md). ``netns`` makes the network namespaces, ``links`` parses the impairments,
``shaper`` applies them to each host's packets, ``wallclock`` flies a wall-clock flight and
``metrics`` measures it from the hosts' own records. Uses ``graph`` (the flight, processes,
progress), never ``faults``.
"""
