"""Every node's parameter table, by node name: what docs/parameters.md is made from
(``scripts/gen_parameters_md.py``) and what the params files in ``config/`` are checked against
(``check_config``; tests/structure/test_parameters.py). The tables themselves live beside their nodes
(``*_params.py``, ``params.QUAD_PARAMS``, ``pdc.CONTROLLER_PARAMS``, ``scenario.SCENARIO_PARAMS``);
each node declares exactly its row's tables (tests/graph/test_node_params.py). No ROS import."""
from __future__ import annotations

from pathlib import Path

from tsquad_controller.controller_params import CONTROLLER_NODE_PARAMS
from tsquad_controller.integral_config import INTEGRAL_PARAMS
from tsquad_controller.pdc import CONTROLLER_PARAMS
from tsquad_dynamics.dynamics_params import DYNAMICS_PARAMS
from tsquad_dynamics.params import QUAD_PARAMS
from tsquad_formation.formation_params import FORMATION_PARAMS, FORMATION_SCENARIO_PARAMS
from tsquad_formation.leader_params import LEADER_PARAMS
from tsquad_formation.markers_params import MARKERS_PARAMS
from tsquad_formation.scenario import SCENARIO_PARAMS
from tsquad_msgs_py.param_spec import markdown_table
from tsquad_msgs_py.param_table import check_params_file

from .clock_params import CLOCK_PARAMS
from .composed_node import COMPOSITION_PARAMS

#: (node name, executable, what it is, its parameters in declaration order)
NODES = (
    ("dynamics", "tsquad_dynamics dynamics_node", "one simulated quadrotor (eq. 3.2 or the T-S model)",
     QUAD_PARAMS + DYNAMICS_PARAMS),
    ("controller", "tsquad_controller controller_node", "the PDC–LQR controller of one quadrotor (eq. 4.5)",
     QUAD_PARAMS + CONTROLLER_PARAMS + INTEGRAL_PARAMS + CONTROLLER_NODE_PARAMS),
    ("leader", "tsquad_formation leader_node", "the leader's reference from the scenario (§5.4)",
     SCENARIO_PARAMS + LEADER_PARAMS),
    ("formation", "tsquad_formation formation_node", "one follower's reference from the potential field (§5)",
     FORMATION_SCENARIO_PARAMS + FORMATION_PARAMS),
    ("markers", "tsquad_formation markers_node", "the fleet's RViz markers and the /fleet/poses summary",
     SCENARIO_PARAMS + MARKERS_PARAMS),
    ("clock", "tsquad_bringup clock_node", "the owner of /clock (lock-step sim time)", CLOCK_PARAMS),
    ("composition", "tsquad_bringup composed_node", "a composed process's own settings (its nodes have theirs)",
     COMPOSITION_PARAMS + SCENARIO_PARAMS),
)
TABLES = {name: table for name, _, _, table in NODES}

#: the params files the fleet gives its nodes (``fleet.fleet_nodes``; ``network.yaml`` on netns hosts).
#: The others in config/ are read by their own readers, which refuse unknown keys themselves:
#: experiments.yaml, disturbances.yaml (also the dynamics node's ``disturbances``), ops/, scenarios/;
#: respawn.yaml is the launcher's respawn policy (launch_ros ``respawn``), not node parameters.
NODE_PARAMS_FILES = ("quadrotor.yaml", "controller.yaml", "fleet.yaml", "network.yaml", "nodes/*.yaml")

_HEAD = """# Node parameters

Generated from the nodes' parameter tables (`ParamSpec`, `tsquad_msgs_py.param_spec`; the list of nodes:
`tsquad_bringup.node_params`) by `python scripts/gen_parameters_md.py`; `tests/structure/test_parameters.py`
checks that this page is what the tables give, and that every key of the params files the fleet gives its
nodes (`config/{quadrotor,controller,fleet,network}.yaml`, `config/nodes/*.yaml`) is a parameter of the node
it names with a value in its range. A node checks the same when it starts: an unknown key in a section naming
it, or a value outside its range or choices, stops it with an error naming the file and the key.

Each node declares these with a full `rcl_interfaces/msg/ParameterDescriptor` on either runtime, so
`ros2 param describe` shows the range (`Min value` / `Max value`), the read-only flag and, as
`Additional constraints`, the choices, an array's entries and whether it may change in flight:

* **read-only** — what the node *is* (its model, its place in the fleet, its wiring): the runtime refuses
  a set (`Trying to set a read-only parameter`);
* **in flight: no** — read at start-up: a set is refused with the reason (`cannot change in flight`);
* **in flight: yes** — taken at once: the node's set callback only validates (range, choices, and e.g.
  "these Q, R give no stabilising gain"), and the change is applied once the set is done (a post-set
  callback: the controller's gain redesign, the formation's new shape).

Ranges are closed, as ROS 2 parameter ranges are; an array's range bounds each entry. Every node also
has the runtime's own `use_sim_time` (bool; and on rclpy `start_type_description_service`). A default "the
scenario file's" is the value the scenario gives: `ros2 param get` reads the value in force.
"""


def markdown() -> str:
    """docs/parameters.md: one section per node."""
    out = [_HEAD]
    for name, exe, what, table in NODES:
        out.append(f"\n## {name} — `{exe}`\n\n{what[0].upper() + what[1:]}.\n\n")
        out.append(markdown_table(table))
    return "".join(out)


def node_params_files(cfg: Path) -> list[Path]:
    """The files of ``NODE_PARAMS_FILES`` in ``cfg``."""
    return sorted(p for pattern in NODE_PARAMS_FILES for p in Path(cfg).glob(pattern))


def check_config(cfg: Path) -> list:
    """Every problem (``ConfigError``, naming file and key) of the node params files in ``cfg``."""
    return [e for f in node_params_files(cfg) for e in check_params_file(f, TABLES)]
