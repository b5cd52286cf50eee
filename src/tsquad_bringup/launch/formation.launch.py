"""ros2 launch tsquad_bringup formation.launch.py scenario:=x ops:=uniform followers:=3

The formation as a ROS 2 launch: the same node list as ``tsquad launch`` (both come from
``tsquad_bringup.graph.fleet.fleet_nodes``), one ``launch_ros`` Node per entry with its params files,
namespace and parameters. Arguments:

* ``scenario`` (x, xy, xyz, sine or a scenario file), ``ops`` (original, uniform),
  ``followers`` (0: the scenario's), ``starts`` (auto, random, formation), ``plant`` (nonlinear, ts);
* each node respawns as ``config/respawn.yaml`` says (launch_ros ``respawn``, ``respawn_delay``);
* ``use_sim_time`` (default false: every node on the wall clock; true adds ``clock_node``,
  the lock-step ``/clock`` owner, flying ``duration`` s).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGS = (
    ("scenario", "x", "scenario name (config/scenarios) or path to a scenario file"),
    ("ops", "original", "operating-point set: original (Table 3.1) or uniform (Table 3.5)"),
    ("followers", "0", "number of followers (0: the scenario's)"),
    ("starts", "auto", "followers' starts: auto (the file's; random when followers changes the count), "
     "random or formation (a few cm from the slots)"),
    ("plant", "nonlinear", "plant model of dynamics_node: nonlinear or ts"),
    ("use_sim_time", "false", "true: lock-step /clock from clock_node; false: wall clock"),
    ("duration", "0", "with use_sim_time: seconds of sim time to fly (0: the scenario's)"),
)


def _nodes(context):
    from tsquad_bringup.graph.fleet import clock_readers, clock_spec, fleet_nodes
    from tsquad_bringup.graph.gain_cache import warm_gain_cache
    from tsquad_formation.scenario import load_scenario, with_overrides
    from tsquad_msgs_py.params_file import config_dir

    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGS}
    sc = with_overrides(load_scenario(arg["scenario"]), int(arg["followers"]) or None, starts=arg["starts"])
    sim_time = arg["use_sim_time"].lower() in ("true", "1", "yes")
    specs = fleet_nodes(sc, sc.path, arg["ops"], config_dir(), arg["plant"])
    warm_gain_cache(sc, arg["ops"], specs)      # designed once here, not in every controller at once
    if sim_time:
        duration = float(arg["duration"]) or sc.duration
        clock = clock_spec(sc, config_dir(), duration, clock_readers(specs) - 1, None)
        # every node starts at once here (tsquad launch starts the clock only once the graph is
        # up): give the clock time to see them all
        clock.params["discovery_timeout_s"] = 120.0
        specs.append(clock)
    actions = []
    for s in specs:
        params = dict(s.params)
        if s.sim_time:
            params["use_sim_time"] = sim_time
        # respawn / respawn_delay: the fleet description's policy (config/respawn.yaml, docs/faults.md)
        actions.append(Node(package=s.package, executable=s.executable, name=s.name, namespace=s.namespace,
                            parameters=[str(f) for f in s.params_files] + [params], output="screen",
                            respawn=s.respawn, respawn_delay=s.respawn_delay))
    return actions


def generate_launch_description():
    return LaunchDescription([DeclareLaunchArgument(n, default_value=d, description=h) for n, d, h in ARGS]
                             + [OpaqueFunction(function=_nodes)])
