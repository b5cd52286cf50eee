"""Faults of a launch: ``--fault``/``--faults`` (docs/faults.md).

Start with ``spec`` (the specs, checked, and their schedule), then ``supervisor`` (applies them on
the lock-step clock, respawns nodes, tells fault exits from crashes; the launcher's
``graph.hooks.Supervision``), ``metrics`` (the figures of one fault) and ``report`` (checks before
the flight; metrics.json entries, table, CSV and plot after). Uses ``graph``, never ``net``.
"""
