# leader_node (tsquad_formation): the leader's reference from a scenario.
/**/leader:
  ros__parameters:
    scenario: x                   # config/scenarios/<name>.yaml or a path
    rate_hz: 50.0
