"""The parameter services every node has (what ``ros2 param`` calls), /parameter_events, and
add_on_set_parameters_callback — through the runtime's own client, on either runtime."""
import os
import subprocess
import sys
import textwrap
import time

import pytest

from tsquad_msgs_py import select

needs_standalone = pytest.mark.skipif(os.environ.get("TSQUAD_RUNTIME") != "standalone",
                                      reason="standalone-only behaviour (rclpy lets a raising callback propagate)")
needs_rclpy = pytest.mark.skipif(not select.rclpy_available(),
                                 reason="rclpy is not importable on this machine (no ROS 2 Jazzy)")

DOUBLE, INTEGER, STRING, DOUBLE_ARRAY = 3, 2, 4, 8


class Remote:
    """Calls /<node>/<service> from a separate node, as ``ros2 param`` does."""

    def __init__(self, rt, target_fqn, server=None):
        self.rt, self.fqn = rt, target_fqn
        self.node = rt.Node("param_client")
        self.ex = rt.SingleThreadedExecutor()
        self.ex.add_node(self.node)
        if server is not None:
            self.ex.add_node(server)
        self.clients = {}

    def call(self, srv_name, **fields):
        from tsquad_msgs_py import srv
        srv_type = getattr(srv, srv_name)
        name = {"ListParameters": "list_parameters", "GetParameters": "get_parameters",
                "SetParameters": "set_parameters", "SetParametersAtomically": "set_parameters_atomically",
                "DescribeParameters": "describe_parameters", "GetParameterTypes": "get_parameter_types"}[srv_name]
        cli = self.clients.get(name)
        if cli is None:
            cli = self.clients[name] = self.node.create_client(srv_type, f"{self.fqn}/{name}")
            assert cli.wait_for_service(timeout_sec=20.0), f"{self.fqn}/{name} not available"
        req = srv_type.Request()
        for k, v in fields.items():
            setattr(req, k, v)
        fut = cli.call_async(req)
        self.ex.spin_until_future_complete(fut, timeout_sec=10.0)
        assert fut.done(), f"no reply from {self.fqn}/{name}"
        return fut.result()

    def set(self, atomically=False, **values):
        from tsquad_msgs_py.msg import Parameter
        ps = [Parameter(name=k, value=value_msg(v)) for k, v in values.items()]
        if atomically:
            return self.call("SetParametersAtomically", parameters=ps).result
        return self.call("SetParameters", parameters=ps).results


def value_msg(v):
    from tsquad_msgs_py.msg import ParameterValue
    if isinstance(v, bool):
        return ParameterValue(type=1, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=DOUBLE, double_value=v)
    if isinstance(v, str):
        return ParameterValue(type=STRING, string_value=v)
    if isinstance(v, list):
        return ParameterValue(type=DOUBLE_ARRAY, double_array_value=v)
    raise TypeError(v)


def make_node(rt):
    n = rt.Node("tuned", namespace="/quad2")
    n.declare_parameter("radius_m", 1.5, rt.ParameterDescriptor(
        description="formation radius", floating_point_range=[rt.FloatingPointRange(from_value=0.2, to_value=10.0)]))
    n.declare_parameter("k_att", 1.0, "attraction gain")
    n.declare_parameter("count", 4, rt.ParameterDescriptor(description="fleet size", read_only=True,
                                                           integer_range=[rt.IntegerRange(from_value=1, to_value=16,
                                                                                          step=1)]))
    n.declare_parameter("frames.world", "map", "world frame")
    n.declare_parameter("frames.deep.x", 1.0)
    n.declare_parameter("gains.q", [10.0, 0.5], "LQR Q diagonal")
    return n


def test_list_get_types_describe(rt):
    n = make_node(rt)
    r = Remote(rt, "/quad2/tuned", n)
    listed = r.call("ListParameters").result
    assert set(listed.names) >= {"use_sim_time", "radius_m", "k_att", "count", "frames.world", "gains.q"}
    assert set(listed.prefixes) >= {"frames", "gains", "frames.deep"}
    one_level = r.call("ListParameters", prefixes=["frames"], depth=1).result
    assert list(one_level.names) == ["frames.world"]
    got = r.call("GetParameters", names=["radius_m", "count", "frames.world", "gains.q"]).values
    assert [v.type for v in got] == [DOUBLE, INTEGER, STRING, DOUBLE_ARRAY]
    assert (got[0].double_value, got[1].integer_value, got[2].string_value, list(got[3].double_array_value)) == \
        (1.5, 4, "map", [10.0, 0.5])
    assert list(r.call("GetParameters", names=["radius_m", "no_such"]).values) == []   # as rclpy
    assert list(r.call("GetParameterTypes", names=["k_att", "frames.world"]).types) == [DOUBLE, STRING]
    d = r.call("DescribeParameters", names=["radius_m", "count"]).descriptors
    assert (d[0].name, d[0].type, d[0].description, d[0].read_only) == ("radius_m", DOUBLE, "formation radius", False)
    fr = d[0].floating_point_range[0]
    assert (fr.from_value, fr.to_value) == (0.2, 10.0) and not d[0].integer_range
    assert (d[1].description, d[1].read_only, d[1].integer_range[0].to_value) == ("fleet size", True, 16)


def test_set_accepts_good_values_and_refuses_bad_ones_with_reasons(rt):
    n = make_node(rt)
    r = Remote(rt, "/quad2/tuned", n)
    ok = r.set(radius_m=2.5)
    assert ok[0].successful and n.get_parameter("radius_m").value == 2.5
    wrong_type = r.set(radius_m="abc")[0]
    assert not wrong_type.successful and wrong_type.reason.startswith("Wrong parameter type")   # rclpy's words
    if rt.get_runtime_name() == "standalone":   # ... and the standalone runtime names the parameter
        assert "'radius_m' expects type double, got string" in wrong_type.reason
    read_only = r.set(count=5)[0]
    assert not read_only.successful and "read-only" in read_only.reason and "count" in read_only.reason
    out_of_range = r.set(radius_m=20.0)[0]
    assert not out_of_range.successful and "radius_m" in out_of_range.reason and "range" in out_of_range.reason
    undeclared = r.set(nope=1.0)[0]
    assert not undeclared.successful and "undeclared" in undeclared.reason.replace("not declared", "undeclared")
    if rt.get_runtime_name() == "standalone":   # rclpy's reason lists no name ("...parameter(s): []")
        assert "'nope'" in undeclared.reason
    assert n.get_parameter("radius_m").value == 2.5 and n.get_parameter("count").value == 4   # nothing refused applied
    # per-parameter results: one good, one bad in the same request
    mixed = r.set(k_att=3.0, radius_m=-1.0)
    assert [m.successful for m in mixed] == [True, False] and n.get_parameter("k_att").value == 3.0


def test_atomic_set_is_all_or_nothing(rt):
    n = make_node(rt)
    r = Remote(rt, "/quad2/tuned", n)
    res = r.set(atomically=True, k_att=5.0, radius_m=99.0)
    assert not res.successful and "radius_m" in res.reason
    assert n.get_parameter("k_att").value == 1.0
    assert r.set(atomically=True, k_att=5.0, radius_m=3.0).successful
    assert (n.get_parameter("k_att").value, n.get_parameter("radius_m").value) == (5.0, 3.0)


def test_on_set_callback_vetoes_with_its_reason(rt):
    n = make_node(rt)
    calls = []

    def on_set(params):
        calls.append([(p.name, p.value) for p in params])
        bad = [p.name for p in params if p.name == "k_att" and p.value < 0]
        return rt.SetParametersResult(successful=not bad, reason=f"{bad[0]} must be >= 0" if bad else "")
    n.add_on_set_parameters_callback(on_set)
    r = Remote(rt, "/quad2/tuned", n)
    res = r.set(k_att=-1.0)[0]
    assert not res.successful and res.reason == "k_att must be >= 0"
    assert n.get_parameter("k_att").value == 1.0
    assert r.set(k_att=2.0)[0].successful and n.get_parameter("k_att").value == 2.0
    assert calls == [[("k_att", -1.0)], [("k_att", 2.0)]]
    # the local API goes through the same callback
    local = n.set_parameters([rt.Parameter("k_att", value=-3.0)])
    assert not local[0].successful and n.get_parameter("k_att").value == 2.0


def test_post_set_callback_runs_once_a_set_is_applied_and_never_for_a_refused_one(rt):
    n = make_node(rt)
    seen = []
    n.add_on_set_parameters_callback(lambda params: rt.SetParametersResult(
        successful=all(p.value >= 0 for p in params if p.name == "k_att"), reason="k_att must be >= 0"))
    n.add_post_set_parameters_callback(
        lambda params: seen.append([(p.name, p.value, n.get_parameter(p.name).value) for p in params]))
    r = Remote(rt, "/quad2/tuned", n)
    assert not r.set(k_att=-1.0)[0].successful and seen == []
    assert not r.set(radius_m=50.0)[0].successful and seen == []          # out of range: no callback either
    assert r.set(k_att=2.0)[0].successful
    assert seen == [[("k_att", 2.0, 2.0)]]                # and the node reads the new value when it runs


@needs_standalone
def test_raising_callback_refuses_instead_of_crashing(rt):
    n = make_node(rt)
    n.add_on_set_parameters_callback(lambda params: 1 / 0)
    r = Remote(rt, "/quad2/tuned", n)
    res = r.set(k_att=2.0)[0]
    assert not res.successful and "ZeroDivisionError" in res.reason and "k_att" in res.reason
    assert r.call("GetParameters", names=["k_att"]).values[0].double_value == 1.0   # node still serving


def test_parameter_events_carry_the_change(rt):
    from tsquad_msgs_py.msg import ParameterEvent
    n = make_node(rt)
    r = Remote(rt, "/quad2/tuned", n)
    events = []
    sub = r.node.create_subscription(ParameterEvent, "/parameter_events",
                                     lambda e: e.node == "/quad2/tuned" and events.append(e), 1000)
    assert sub.wait_for_publishers(1, 10.0)
    assert r.set(radius_m=4.0)[0].successful
    deadline = time.monotonic() + 10
    while not any(e.changed_parameters for e in events) and time.monotonic() < deadline:
        r.ex.spin_once(0.1)
    changed = [p for e in events for p in e.changed_parameters]
    assert [(p.name, p.value.type, p.value.double_value) for p in changed] == [("radius_m", DOUBLE, 4.0)]


def test_out_of_range_override_is_refused_at_declaration():
    from tsquad_msgs_py import runtime as rt
    rt.init(["prog", "--ros-args", "-p", "radius_m:=50.0"])
    try:
        n = rt.Node("ranged")
        with pytest.raises(rt.ParameterError, match="radius_m"):
            n.declare_parameter("radius_m", 1.5, rt.ParameterDescriptor(
                floating_point_range=[rt.FloatingPointRange(from_value=0.2, to_value=10.0)]))
    finally:
        rt.shutdown()


# --- another process, the other runtime where rclpy exists --------------------------------------------
PEER = """
import sys
from tsquad_msgs_py import runtime as rt
rt.init([])
n = rt.Node(sys.argv[1], namespace="/quad9")
n.declare_parameter("rate_hz", 100.0, "control rate")
ex = rt.SingleThreadedExecutor(); ex.add_node(n)
print("READY", rt.get_runtime_name(), flush=True)
import time; end = time.monotonic() + 30
while time.monotonic() < end: ex.spin_once(0.2)
"""


@pytest.mark.parametrize("peer_runtime", ["same", "other"])
def test_parameters_of_a_node_in_another_process(rt, peer_runtime):
    other = "standalone" if rt.get_runtime_name() == "rclpy" else "rclpy"
    if peer_runtime == "other" and not select.rclpy_available():
        pytest.skip("rclpy is not importable on this machine (no ROS 2 Jazzy)")
    runtime = other if peer_runtime == "other" else rt.get_runtime_name()
    # a node name per test: a killed peer's endpoints stay in the graph until its DDS lease expires
    p = subprocess.Popen([sys.executable, "-c", textwrap.dedent(PEER), f"far_{peer_runtime}"], stdout=subprocess.PIPE,
                         text=True, env=dict(os.environ, TSQUAD_RUNTIME=runtime))
    try:
        assert p.stdout.readline().split() == ["READY", runtime]
        r = Remote(rt, f"/quad9/far_{peer_runtime}")
        assert r.call("GetParameters", names=["rate_hz"]).values[0].double_value == 100.0
        assert r.set(rate_hz=250.0)[0].successful
        assert r.call("GetParameters", names=["rate_hz"]).values[0].double_value == 250.0
        assert not r.set(rate_hz="fast")[0].successful
        assert r.call("DescribeParameters", names=["rate_hz"]).descriptors[0].description == "control rate"
    finally:
        p.kill()
        p.wait()


def test_get_parameters_latency_p99_below_100ms(rt):
    """`ros2 param get`'s call, from this process's client to a node in another process:
    100 get_parameters round trips once the service is discovered; target p99 < 100 ms."""
    p = subprocess.Popen([sys.executable, "-c", textwrap.dedent(PEER), "far_latency"], stdout=subprocess.PIPE,
                         text=True, env=dict(os.environ, TSQUAD_RUNTIME=rt.get_runtime_name()))
    try:
        assert p.stdout.readline().split()[0] == "READY"
        r = Remote(rt, "/quad9/far_latency")
        r.call("GetParameters", names=["rate_hz"])            # discovery and first call
        times = []
        for _ in range(100):
            t0 = time.perf_counter()
            v = r.call("GetParameters", names=["rate_hz"]).values[0].double_value
            times.append(time.perf_counter() - t0)
            assert v == 100.0
        times.sort()
        p50, p99 = times[49] * 1e3, times[98] * 1e3
        print(f"get_parameters round trip over 100 calls: p50 {p50:.2f} ms, p99 {p99:.2f} ms, "
              f"max {times[-1] * 1e3:.2f} ms")
        assert p99 < 100.0, f"p99 {p99:.1f} ms"
    finally:
        p.kill()
        p.wait()
