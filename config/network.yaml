# Node parameters of `tsquad launch --hosts netns` (docs/network.md), applied after config/nodes/*.yaml.
# Only what crosses the network changes: a formation node hears the leader and its neighbours
# over the (impaired) link, so their samples arrive one link delay old (150 ms ± 20 ms in the
# issue's case) and, after a loss, late by a retransmission. The control loop (dynamics and
# controller of one vehicle, same host) keeps its local timeouts.
/**/formation:
  ros__parameters:
    # no fresh leader/own state for this long: publish nothing (the controller holds hover);
    # 0.2 s on one host; here one link delay + jitter + a retransmit round trip (2 x 170 ms) fits
    odom_timeout_s: 0.6
    max_stamp_age_s: 1.0          # inputs older than this are dropped as stale
    # a state stream over a lossy link: a lost sample is superseded 10-20 ms later, while a reliable
    # reader holds every newer sample until the retransmission (~3 link delays) arrives
    input_reliability: best_effort
/**/markers:
  ros__parameters:
    max_stamp_age_s: 1.0
