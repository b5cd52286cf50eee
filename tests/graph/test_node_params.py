"""Each node declares exactly its parameter table (``tsquad_bringup.node_params``), with the descriptors
``ros2 param describe`` shows; a set the table forbids is refused with the reason, an accepted one is
applied after the set (post-set: the controller's gain redesign, the formation's new shape); the params
files a node is given are checked when it starts. On whichever runtime the tests run (rclpy too)."""
import numpy as np
import pytest
from helpers import spin_until
from test_nodes import _cfg, capture

FLEET = ("quadrotor.yaml", "controller.yaml", "fleet.yaml")
#: what the runtime declares on every node (rclpy 7 also start_type_description_service)
RUNTIME_OWN = {"use_sim_time", "start_type_description_service"}


def _nodes(rt):
    from tsquad_bringup.clock_node import ClockNode
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_dynamics.dynamics_node import DynamicsNode
    from tsquad_formation.formation_node import FormationNode
    from tsquad_formation.leader_node import LeaderNode
    from tsquad_formation.markers_node import MarkersNode
    return {"dynamics": DynamicsNode(namespace="/quad1"), "controller": ControllerNode(namespace="/quad1"),
            "leader": LeaderNode(namespace="/quad0"), "formation": FormationNode(namespace="/quad1"),
            "markers": MarkersNode(), "clock": ClockNode()}


def test_each_node_declares_its_table_with_ranges_choices_and_flags(rt_args):
    rt = rt_args(*_cfg(*FLEET), "-p", "index:=1")
    from tsquad_bringup.node_params import TABLES
    for name, node in _nodes(rt).items():
        table = TABLES[name]
        assert set(node.list_parameters([], 0).names) - RUNTIME_OWN == {s.name for s in table}, name
        for s in table:
            d = node.describe_parameter(s.name)
            assert (d.read_only, d.additional_constraints) == (s.read_only, s.constraints), s.name
            fr = [(r.from_value, r.to_value) for r in d.floating_point_range]
            ir = [(r.from_value, r.to_value) for r in d.integer_range]
            assert fr + ir == ([tuple(s.range[:2])] if s.range and s.type in (2, 3) else []), s.name
        node.destroy_node()


def test_a_set_the_table_forbids_is_refused_with_the_reason(rt_args):
    rt = rt_args(*_cfg("fleet.yaml"), "-p", "index:=1")
    from tsquad_formation.formation_node import FormationNode
    f = FormationNode(namespace="/quad1")

    def refused(name, value):
        r = f.set_parameters([rt.Parameter(name, value=value)])[0]
        assert not r.successful
        return r.reason
    # rclpy's own wording for a range (both runtimes), and a choice outside the table
    assert refused("radius_m", 5000.0) == "Parameter radius_m out of range Min: 0.01, Max: 1000.0, value: 5000.0"
    assert refused("delay_compensation", "fast") == ("Parameter delay_compensation must be one of: none, predict; "
                                                     "value: 'fast'")
    assert refused("index", 2) == "Trying to set a read-only parameter: index."
    assert "rate_hz cannot change in flight" in refused("rate_hz", 25.0)
    assert f.get_parameter("rate_hz").value == 50.0 and f.get_parameter("radius_m").value == 1.5


def test_formation_parameters_read_the_values_in_force_and_a_new_radius_is_applied(rt_args):
    rt = rt_args(*_cfg("fleet.yaml"), "-p", "index:=2", "-p", "k_rep:=2.0")
    from tsquad_formation.formation_node import FormationNode
    f = FormationNode(namespace="/quad2")
    got = {n: f.get_parameter(n).value for n in ("radius_m", "followers", "k_att", "k_rep", "neighbours")}
    assert got == {"radius_m": 1.5, "followers": 3, "k_att": f.sc.k_att, "k_rep": 2.0,       # x: R = 1.5 m, n = 3
                   "neighbours": ["/quad1", "/quad3"]} and f.sc.k_rep == 2.0
    cap = capture(f)
    assert f.set_parameters([rt.Parameter("radius_m", value=2.0)])[0].successful
    assert f.sc.radius == 2.0 and f.decision.sc.radius == 2.0                     # applied once the set is done
    assert f.sc.spacing == pytest.approx(2 * 2.0 * np.sin(np.pi / 3))             # d = 2R sin(π/n), eq. 5.6
    assert "formation re-shaped: R = 2 m" in cap.text("info")


def test_controller_refuses_unstabilising_weights_and_redesigns_after_an_accepted_set(rt_args):
    rt = rt_args(*_cfg(*FLEET))
    from tsquad_controller.controller_node import ControllerNode
    ctl = ControllerNode(namespace="/quad3")
    old = ctl.logic.ctrl
    q = list(ctl.get_parameter("controller.Q_diag").value)
    q[6] = 0.0                                                     # no weight on x: an integrator unseen
    r = ctl.set_parameters([rt.Parameter("controller.Q_diag", value=q)])[0]
    assert not r.successful and "eigenvalue 0" in r.reason and not ctl.redesign.busy
    assert ctl.get_parameter("controller.Q_diag").value[6] == 6.0
    heavier = [4.0 * v for v in ctl.get_parameter("controller.R_diag").value]
    cap = capture(ctl)
    assert ctl.set_parameters([rt.Parameter("controller.R_diag", value=heavier)])[0].successful
    assert "new weights for controller.R_diag: designing" in cap.text("info")   # by the post-set callback
    assert ctl.logic.ctrl is old                                   # flying the old gains meanwhile
    ex = rt.SingleThreadedExecutor()
    ex.add_node(ctl)
    assert spin_until(ex, lambda: ctl.logic.ctrl is not old, timeout=60)      # the watchdog swaps it in whole
    np.testing.assert_array_equal(ctl.logic.ctrl.cfg.R, heavier)
    assert np.abs(ctl.logic.ctrl.K).max() < np.abs(old.K).max()                # heavier R: smaller gains


def test_leader_takes_its_start_time_after_the_set(rt_args):
    rt = rt_args("-p", "wait_for_start:=true")
    from tsquad_formation.leader_node import LeaderNode
    lead = LeaderNode(namespace="/quad0")
    assert lead.t0_ns is None
    assert lead.set_parameters([rt.Parameter("start_time_s", value=12.5)])[0].successful
    assert lead.t0_ns == 12_500_000_000


@pytest.mark.parametrize("body, key, words", [
    ("/**/formation:\n  ros__parameters:\n    radus_m: 2.0\n", "radus_m", "not a parameter of /quad1/formation"),
    ("/**/formation:\n  ros__parameters:\n    rate_hz: -5.0\n", "rate_hz", "out of range Min: 0.1"),
    ("/quad1/formation:\n  ros__parameters:\n    on_dropout: never\n", "on_dropout", "one of: respace, keep"),
])
def test_a_bad_key_in_a_params_file_stops_the_node_naming_file_and_key(rt_args, tmp_path, body, key, words):
    bad = tmp_path / "bad.yaml"
    bad.write_text(body + "/**:\n  ros__parameters:\n    no_node_has_this: 1\n")   # for every node: ignored
    rt_args(*_cfg("fleet.yaml"), "--params-file", str(bad), "-p", "index:=1")
    from tsquad_formation.formation_node import FormationNode
    from tsquad_msgs_py.params_file import ConfigError
    with pytest.raises(ConfigError) as ei:
        FormationNode(namespace="/quad1")
    assert (ei.value.path, ei.value.field) == (str(bad), key) and words in str(ei.value), str(ei.value)
