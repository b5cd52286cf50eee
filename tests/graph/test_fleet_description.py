"""The fleet description is the one list of nodes: tsquad launch, the launch file and the offline
graph simulation read each node's parameters from it (node-specific sections included)."""
import shutil

import numpy as np
import pytest

pytestmark = pytest.mark.standalone_only   # no runtime under test, or the standalone one pinned


def _config_with(tmp_path, extra: str):
    from tsquad_msgs_py.params_file import config_dir
    cfg = tmp_path / "config"
    shutil.copytree(config_dir(), cfg)
    with open(cfg / "nodes" / "controller.yaml", "a") as f:
        f.write(extra)
    return cfg


def test_a_node_specific_section_reaches_the_offline_graph_simulation(tmp_path):
    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_bringup.graph.metrics import vehicle_controllers
    from tsquad_formation.scenario import load_scenario
    cfg = _config_with(tmp_path, "/quad1/controller:\n  ros__parameters:\n    controller:\n"
                                 "      R_diag: [4.0, 8.0, 8.0, 4000.0]\n")
    sc = load_scenario("x")
    specs = fleet_nodes(sc, sc.path, "original", cfg)
    ctrls = vehicle_controllers(sc, "original", specs)
    assert len(ctrls) == sc.n_vehicles
    np.testing.assert_array_equal(ctrls[1].cfg.R, [4.0, 8.0, 8.0, 4000.0])     # what /quad1/controller is given
    for k in (0, 2, 3):
        np.testing.assert_array_equal(ctrls[k].cfg.R, [1.0, 2.0, 2.0, 1000.0])  # config/controller.yaml
    assert ctrls[0] is ctrls[2]                                               # equal configurations share one
    # a 4x heavier R gives smaller gains: the section changed the design, not just a field
    assert np.abs(ctrls[1].K).max() < np.abs(ctrls[0].K).max()


def test_every_node_gets_its_params_files_and_overrides():
    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_formation.scenario import load_scenario
    from tsquad_msgs_py.params_file import config_dir
    sc = load_scenario("x")
    specs = fleet_nodes(sc, sc.path, "uniform", config_dir())
    names = sorted((s.namespace, s.name) for s in specs)
    assert names == sorted([(f"/quad{k}", n) for k in range(4) for n in ("dynamics", "controller")]
                           + [("/quad0", "leader")] + [(f"/quad{k}", "formation") for k in (1, 2, 3)]
                           + [("/", "markers")])
    ctrl = next(s for s in specs if s.fqn == "/quad2/controller")
    given = ctrl.parameters()
    assert given["ops"] == "uniform" and given["use_sim_time"] is True
    assert given["quad.mass_kg"] == 0.486                                       # Table 3.4 via quadrotor.yaml
    assert given["reference_timeout_s"] == 0.3                                  # nodes/controller.yaml
    assert all(s.package and s.executable for s in specs)                       # ros2 run / launch_ros names
    dyn = next(s for s in specs if s.fqn == "/quad3/dynamics")
    assert dyn.parameters()["initial_position"] == [float(v) for v in sc.follower_starts[2]]


def test_a_resized_fleet_from_formation_starts_is_the_same_scenario_in_every_node():
    # tsquad launch --followers 7 --starts formation: the plants start where the launcher's (and the
    # offline twin's) scenario says, and each node that loads the scenario from its parameters
    # (declare_scenario) builds the same one, geometry and starts
    from types import SimpleNamespace

    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_formation.scenario import declare_scenario, load_scenario, with_overrides
    from tsquad_msgs_py.params_file import config_dir
    sc = with_overrides(load_scenario("x"), 7, starts="formation")
    specs = fleet_nodes(sc, "x", "original", config_dir())
    loaders = [s for s in specs if s.name in ("leader", "formation", "markers")]
    assert len(loaders) == 1 + 7 + 1

    class Node:
        def __init__(self, given):
            self.given = given

        def declare_parameter(self, name, default, description=""):
            return SimpleNamespace(value=self.given.get(name, default))

    for spec in loaders:
        assert spec.params["starts"] == "formation" and spec.params["followers"] == 7
        mine = declare_scenario(Node(spec.params))
        np.testing.assert_array_equal(mine.follower_starts, sc.follower_starts)
        assert (mine.n, mine.spacing, mine.planar) == (7, sc.spacing, True)
    for k in range(1, 8):
        dyn = next(s for s in specs if s.fqn == f"/quad{k}/dynamics")
        start = np.array(dyn.parameters()["initial_position"])
        np.testing.assert_array_equal(start, sc.follower_starts[k - 1])
        # a few cm from its slot: within 0.05 min(R, d) of radius R around the leader
        assert abs(np.linalg.norm(start - sc.leader_start) - sc.radius) <= 0.05 * min(sc.radius, sc.spacing)
    plain = fleet_nodes(load_scenario("x"), "x", "original", config_dir())
    assert all("starts" not in s.params for s in plain)       # the file's starts: nothing to pass


def test_default_layout_is_one_process_per_vehicle_and_large_layouts_get_advice():
    from tsquad_bringup.graph.fleet import DEFAULT_COMPOSITION, layout_advice, process_count
    assert DEFAULT_COMPOSITION == "vehicle"
    assert process_count(41, "none", 2) == 125 and process_count(41, "vehicle", 2) == 43
    assert process_count(41, "split", 2) == 4 and process_count(41, "fleet", 2) == 3
    assert layout_advice(4, "none", 2) is None and layout_advice(41, "vehicle", 2) is None
    text = layout_advice(41, "none", 2)
    assert "--composition vehicle (43 processes" in text and "--composition split (4 processes" in text
    assert "--composition vehicle" not in layout_advice(100, "vehicle", 2)


def test_per_node_parameters_reach_nodes_in_composed_processes(tmp_path):
    """--controller pid (and the benchmark's latency log) are per-node-name parameters: in a composed
    layout they go in a params file with one section per hosted node, which the offline twin reads too."""
    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_bringup.graph.prepare import composed_node_params
    from tsquad_formation.scenario import load_scenario
    from tsquad_msgs_py.params_file import config_dir, node_parameters
    sc = load_scenario("x")
    specs = fleet_nodes(sc, sc.path, "original", config_dir(), composition="vehicle")
    composed_node_params(specs, {"controller": {"control_law": "pid"}, "dynamics": {"latency_log": "l_{ns}.txt"}},
                          tmp_path)
    host = next(s for s in specs if ("controller", "/quad2") in s.hosts)
    assert node_parameters(host.params_files, "/quad2/controller")["control_law"] == "pid"
    assert node_parameters(host.params_files, "/quad2/dynamics")["latency_log"] == "l_quad2.txt"
    assert "control_law" not in node_parameters(host.params_files, "/quad2/formation")
    from tsquad_bringup.graph.metrics import vehicle_controllers
    assert all(type(c).__name__ == "PIDController" for c in vehicle_controllers(sc, "original", specs))


def test_respawn_policy_per_node_with_a_per_vehicle_override(tmp_path):
    """config/respawn.yaml reaches every NodeSpec (what tsquad launch and the launch file's launch_ros
    Node(respawn=..., respawn_delay=...) use); a section for one vehicle overrides the wildcard."""
    import pytest

    from tsquad_bringup.graph.fleet import fleet_nodes
    from tsquad_formation.scenario import load_scenario
    from tsquad_msgs_py.params_file import ConfigError
    cfg = _config_with(tmp_path, "")
    with open(cfg / "respawn.yaml", "a") as f:
        f.write("/quad2/controller:\n  ros__parameters:\n    respawn: false\n    respawn_delay: 2.5\n")
    sc = load_scenario("x")
    by = {s.fqn: s for s in fleet_nodes(sc, sc.path, "original", cfg)}
    assert (by["/quad1/controller"].respawn, by["/quad1/controller"].respawn_delay) == (True, 1.0)
    assert (by["/quad2/controller"].respawn, by["/quad2/controller"].respawn_delay) == (False, 2.5)
    assert by["/quad1/formation"].respawn and not by["/quad1/dynamics"].respawn and not by["/quad0/leader"].respawn
    assert by["/markers"].respawn_delay == 1.0
    with open(cfg / "respawn.yaml", "a") as f:
        f.write("/quad3/formation:\n  ros__parameters:\n    respawn: 'yes'\n")
    with pytest.raises(ConfigError, match=r"/quad3/formation\.respawn"):
        fleet_nodes(sc, sc.path, "original", cfg)
