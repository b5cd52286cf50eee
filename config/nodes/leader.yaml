# leader_node (tsquad_formation): the leader's reference from a scenario.
# Every parameter of the node, its range and whether it may change in flight: docs/parameters.md
/**/leader:
  ros__parameters:
    scenario: x                   # config/scenarios/<name>.yaml or a path
    rate_hz: 50.0
