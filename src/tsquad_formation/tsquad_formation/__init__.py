"""tsquad_formation: the leader-follower potential-field formation (thesis chapter 5) and its nodes.

Start with ``potentials`` (eq. 5.6-5.28) and ``offsets`` (the offset law and the follower
references, eq. 5.3, 5.9), then ``scenario`` (config/scenarios/*.yaml) and ``fleet_sim`` (the
offline flight of a fleet).

* the offline fleet: ``fleet_sim``, ``fleet_kernel`` (its compiled loop), ``neighbours`` (who
  senses whom), ``trajectories`` (the leader's reference), ``formation_metrics``, ``plots``,
  ``experiment`` (one flight end to end), ``divergence`` (the error a diverged flight raises);
* delayed, lossy inputs (docs/delay.md): ``delay`` (the link model, prediction), ``fleet_comm`` and
  ``comm_kernel`` (the fleet over that network), ``delay_sweep``, ``delay_targets``, ``delay_plots``;
* in the graph: ``logic`` and ``offset_one`` (what ``formation_node`` computes), ``membership``
  (members lost and back), ``neighbour_set``, ``reference_record``; the shells ``leader_node``,
  ``formation_node``, ``markers_node``.
"""
