# Node graph (tsquad launch / ros2 run): rates, frames and input checks shared by every
# node of the fleet. ROS 2 params-file format; "/**" applies to every node, each node
# reads only the parameters it declares. Per-node settings: config/nodes/*.yaml.
# The offline reference simulation of the graph (tsquad_bringup.graph.metrics) reads
# the same files, so its rates are the graph's.
/**:
  ros__parameters:
    world_frame: map              # REP-105 world-fixed frame (ENU) shared by the fleet
    max_stamp_age_s: 0.5          # inputs older than this (node clock) are dropped
