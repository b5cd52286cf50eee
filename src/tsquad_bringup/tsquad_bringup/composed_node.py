"""composed_node: several nodes of the fleet in one process on one executor (ROS 2 composition).

Same node classes, names, namespaces, topics and parameters as the one-process-per-node
graph; only the process boundary moves.  Which nodes: parameter ``vehicles`` (list of
vehicle numbers; [-1] = every vehicle of the scenario) gets dynamics + controller and the
leader (vehicle 0) or formation node (followers) of each; ``with_markers`` adds the markers
node.  Per-vehicle initial positions come from the scenario (as the launcher sets them).

    python -m tsquad_bringup.composed_node --ros-args --params-file config/quadrotor.yaml ... \
        -p scenario:=x -p vehicles:=[0,1] -p use_sim_time:=true
"""
from __future__ import annotations

import sys

from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.nodekit import spin_composed
from tsquad_msgs_py.param_spec import ParamSpec
from tsquad_msgs_py.param_table import declare_table

#: the container's own parameters (read with a throw-away node named ``composition``), after the scenario's
COMPOSITION_PARAMS = (
    ParamSpec("vehicles", [-1], "vehicle numbers this process hosts (dynamics, controller and leader or formation "
              "node each); [-1]: every vehicle of the scenario", range=(-1, 100000), read_only=True),
    ParamSpec("with_markers", False, "host the markers node too", read_only=True),
)


def _settings():
    """Read the container's own parameters with a throw-away node."""
    from tsquad_formation.scenario import declare_scenario
    n = rt.Node("composition")
    v = declare_table(n, COMPOSITION_PARAMS)
    sc = declare_scenario(n)
    n.destroy_node()
    return sc, v["vehicles"], v["with_markers"]


def factories():
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_formation.formation_node import FormationNode
    from tsquad_formation.leader_node import LeaderNode
    from tsquad_formation.markers_node import MarkersNode

    sc, vehicles, markers = _settings()
    if list(vehicles) == [-1]:
        vehicles = list(range(sc.n_vehicles))
    starts = [sc.leader_start] + list(sc.follower_starts)
    out = []
    for k in vehicles:
        ns = f"/quad{k}"
        pos = "[" + ", ".join(repr(float(v)) for v in starts[k]) + "]"
        # "--ros-args" first: rclpy ignores node arguments outside it (the vehicles all started at 0)
        out.append(lambda ns=ns, pos=pos: DynamicsNode(namespace=ns,
                                                       cli_args=["--ros-args", "-p", f"initial_position:={pos}"]))
        out.append(lambda ns=ns: ControllerNode(namespace=ns))
        if k == 0:
            out.append(lambda ns=ns: LeaderNode(namespace=ns))
        else:
            out.append(lambda ns=ns, k=k: FormationNode(namespace=ns, cli_args=["--ros-args", "-p", f"index:={k}"]))
    if markers:
        out.append(lambda: MarkersNode(namespace="/"))
    return out


def main(args=None) -> int:
    return spin_composed(None, args, "composed_node", factories_fn=factories)


if __name__ == "__main__":
    sys.exit(main())
