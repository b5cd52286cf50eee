"""Services on the runtime: round trips through its own client, rmw_cyclonedds's wire seen by a plain
Cyclone DDS peer (topics, type names, request-id header, USER_DATA), the graph, and rclpy interop."""
import dataclasses
import os
import subprocess
import sys
import textwrap
import time

import pytest

from tsquad_msgs_py import select, typehash

HERE = os.path.dirname(os.path.abspath(__file__))
needs_standalone = pytest.mark.skipif(os.environ.get("TSQUAD_RUNTIME") != "standalone",
                                      reason="checks the standalone runtime's DDS entities")
needs_rclpy = pytest.mark.skipif(not select.rclpy_available(),
                                 reason="rclpy is not importable on this machine (no ROS 2 Jazzy)")


def fill(msg, **fields):
    """Set fields on a message of either runtime (rclpy messages are not dataclasses)."""
    for k, v in fields.items():
        setattr(msg, k, v)
    return msg


def spin_until_done(rt, node, fut, timeout=10.0):
    rt.spin_until_future_complete(node, fut, timeout_sec=timeout)
    assert fut.done(), "no reply within %.0f s" % timeout
    return fut.result()


def test_round_trip_through_own_client(rt):
    from tsquad_msgs_py.srv import SetBool
    node = rt.Node("server")
    seen = []

    def arm(req, resp):
        seen.append(req.data)
        resp.success = not req.data
        resp.message = f"armed={req.data} ü"
        return resp
    node.create_service(SetBool, "~/arm", arm)
    cli = node.create_client(SetBool, "/server/arm")
    assert cli.wait_for_service(timeout_sec=5.0)
    for value in (True, False, True):
        r = spin_until_done(rt, node, cli.call_async(SetBool.Request(data=value)))
        assert (r.success, r.message) == (not value, f"armed={value} ü")
    assert seen == [True, False, True]


def test_concurrent_calls_get_their_own_replies(rt):
    """Replies are matched to requests by sequence number, and to clients by the header guid."""
    from tsquad_msgs_py.srv import SetBool
    node = rt.Node("srv")
    node.create_service(SetBool, "echo", lambda q, r: fill(r, success=q.data, message=str(q.data)))
    a, b = node.create_client(SetBool, "echo"), node.create_client(SetBool, "echo")
    assert a.wait_for_service(5.0) and b.wait_for_service(5.0)
    futs = [(c, v, c.call_async(SetBool.Request(data=v))) for c, v in ((a, True), (b, False), (a, False), (b, True))]
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + 10
    while not all(f.done() for *_, f in futs) and time.monotonic() < deadline:
        ex.spin_once(0.1)
    assert [f.result().message for *_, f in futs] == ["True", "False", "False", "True"]


def test_wait_for_service_times_out_then_sees_a_late_server(rt):
    from tsquad_msgs_py.srv import Trigger
    node = rt.Node("c")
    cli = node.create_client(Trigger, "/late")
    t0 = time.monotonic()
    assert cli.wait_for_service(timeout_sec=0.3) is False
    assert 0.25 < time.monotonic() - t0 < 3.0
    assert not cli.service_is_ready()
    other = rt.Node("late_server")
    other.create_service(Trigger, "/late", lambda q, r: fill(r, success=True, message="here"))
    assert cli.wait_for_service(timeout_sec=5.0)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(other)
    fut = cli.call_async(Trigger.Request())
    ex.spin_until_future_complete(fut, 10.0)
    assert fut.result().message == "here"


@needs_standalone
def test_wrong_request_type_and_raising_callback_name_the_service(rt):
    from tsquad_msgs_py.srv import SetBool, Trigger
    node = rt.Node("bad")
    node.create_service(Trigger, "boom", lambda q, r: 1 / 0)
    cli = node.create_client(Trigger, "boom")
    with pytest.raises(TypeError, match="boom.*Trigger"):
        cli.call_async(SetBool.Request(data=True))
    assert cli.wait_for_service(5.0)
    fut = cli.call_async(Trigger.Request())
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    with pytest.raises(RuntimeError, match="service /boom: callback raised ZeroDivisionError"):
        ex.spin_until_future_complete(fut, 5.0)


# --- the wire, seen by a plain Cyclone DDS participant ---------------------------------------------
def _wrapper_struct(typename, fields):
    """rmw_cyclonedds's request wrapper as an ordinary IDL struct: guid, seq, then the payload."""
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl import types as t
    ns = {"__annotations__": {"guid": t.uint64, "seq": t.int64, **fields}}
    return dataclasses.dataclass(type(typename.split("::")[-1], (IdlStruct,), ns, typename=typename))


@needs_standalone
def test_plain_dds_client_sees_rmw_cyclonedds_wire(rt):
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
    from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from tsquad_msgs_py.srv import SetBool

    node = rt.Node("wire", namespace="/quad3")
    node.create_service(SetBool, "~/arm", lambda q, r: fill(r, success=q.data, message="ok"))

    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    Req = _wrapper_struct("std_srvs::srv::dds_::SetBool_Request_", {"data": bool})
    Rep = _wrapper_struct("std_srvs::srv::dds_::SetBool_Response_", {"success": bool, "message": str})
    qos = [Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10),
           Policy.DataRepresentation(use_cdrv0_representation=True)]
    w = DataWriter(dp, Topic(dp, "rq/quad3/wire/armRequest", Req),
                   qos=Qos(*qos, Policy.Userdata(b"clientid=01.02;"
                                                 + typehash.user_data("std_srvs/srv/SetBool_Request"))))
    r = DataReader(dp, Topic(dp, "rr/quad3/wire/armReply", Rep),
                   qos=Qos(*qos, Policy.Userdata(b"clientid=01.02;"
                                                 + typehash.user_data("std_srvs/srv/SetBool_Response"))))
    # the service's endpoints: names, types, USER_DATA as rmw_cyclonedds_cpp writes them (waiting on
    # the builtin topics' read conditions until discovery has delivered both)
    any_state = SampleState.Any | ViewState.Any | InstanceState.Any
    brs = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)
    brp = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    bws = WaitSet(dp)
    bws.attach(ReadCondition(brs, any_state))
    bws.attach(ReadCondition(brp, any_state))
    subs, pubs = [], []
    deadline = time.monotonic() + 10
    while not (subs and pubs) and time.monotonic() < deadline:
        bws.wait(duration(milliseconds=500))
        subs += [s for s in brs.take(200)
                 if s.topic_name == "rq/quad3/wire/armRequest" and s.participant_key != dp.guid]
        pubs += [s for s in brp.take(200) if s.topic_name == "rr/quad3/wire/armReply" and s.participant_key != dp.guid]
    assert len(subs) == 1 and len(pubs) == 1
    assert subs[0].type_name == "std_srvs::srv::dds_::SetBool_Request_"
    assert pubs[0].type_name == "std_srvs::srv::dds_::SetBool_Response_"
    ud_rq, ud_rs = subs[0].qos[Policy.Userdata].data.decode(), pubs[0].qos[Policy.Userdata].data.decode()
    sid = ud_rq.split(";")[0]
    assert sid.startswith("serviceid=") and ud_rs.startswith(sid + ";")     # one id on both endpoints
    assert ud_rq.endswith(";typehash=" + typehash.type_hash("std_srvs/srv/SetBool_Request") + ";")
    assert ud_rs.endswith(";typehash=" + typehash.type_hash("std_srvs/srv/SetBool_Response") + ";")

    ws = WaitSet(dp)
    ws.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
    guid = 0xF00DF00D12345678
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    got = []
    deadline = time.monotonic() + 10
    seq = 41
    while not got and time.monotonic() < deadline:
        if w.get_publication_matched_status().current_count and r.get_subscription_matched_status().current_count:
            seq += 1
            w.write(Req(guid=guid, seq=seq, data=True))
        ex.spin_once(0.2)
        ws.wait(duration(milliseconds=50))
        got = r.take(10)
    assert got, "no reply from the service"
    assert (got[0].guid, got[0].seq, got[0].success, got[0].message) == (guid, seq, True, "ok")


@needs_standalone
def test_service_endpoints_are_in_ros_discovery_info(rt):
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from tsquad_msgs_py import qos as Q
    from tsquad_msgs_py.idl import message_class
    from tsquad_msgs_py.srv import Trigger
    node = rt.Node("announced")
    srv = node.create_service(Trigger, "~/go", lambda q, r: r)
    cli = node.create_client(Trigger, "/elsewhere")
    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    T = "rmw_dds_common/msg/ParticipantEntitiesInfo"
    rd = DataReader(dp, Topic(dp, "ros_discovery_info", message_class(T)),
                    # keyless topic: one instance for every participant's announcement, so keep more than 1
                    qos=Q.to_dds(Q.QoSProfile(depth=100, durability=Q.DurabilityPolicy.TRANSIENT_LOCAL),
                                 typehash.user_data(T)))
    want_r = {bytes(srv._reader.guid.bytes), bytes(cli._reader.guid.bytes)}
    want_w = {bytes(srv._writer.guid.bytes), bytes(cli._writer.guid.bytes)}
    from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
    ws = WaitSet(dp)
    ws.attach(ReadCondition(rd, SampleState.Any | ViewState.Any | InstanceState.Any))
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        ws.wait(int(0.5e9))
        for s in rd.take(100):
            for n in s.node_entities_info_seq:
                if n.node_name == "announced":
                    readers = {bytes(g.data) for g in n.reader_gid_seq}
                    writers = {bytes(g.data) for g in n.writer_gid_seq}
                    if want_r <= readers and want_w <= writers:
                        return
    pytest.fail("service/client endpoints not announced on ros_discovery_info")


# --- rclpy interop (ROS 2 Jazzy machines) -------------------------------------------------------------
SERVER = """
import sys
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.srv import SetBool
rt.init([])
n = rt.Node("peer_server")
def cb(q, r):
    r.success = q.data; r.message = rt.get_runtime_name(); return r
n.create_service(SetBool, "/interop/arm", cb)
print("READY", rt.get_runtime_name(), flush=True)
ex = rt.SingleThreadedExecutor(); ex.add_node(n)
import time; end = time.monotonic() + 30
while time.monotonic() < end: ex.spin_once(0.2)
"""


@needs_rclpy
def test_service_across_runtimes(rt):
    """The peer server runs on the other runtime; this process's client calls it."""
    from tsquad_msgs_py.srv import SetBool
    other = "standalone" if rt.get_runtime_name() == "rclpy" else "rclpy"
    p = subprocess.Popen([sys.executable, "-c", textwrap.dedent(SERVER)], stdout=subprocess.PIPE, text=True,
                         env=dict(os.environ, TSQUAD_RUNTIME=other))
    try:
        assert p.stdout.readline().split() == ["READY", other]
        node = rt.Node("interop_client")
        cli = node.create_client(SetBool, "/interop/arm")
        assert cli.wait_for_service(timeout_sec=10.0)
        r = spin_until_done(rt, node, cli.call_async(SetBool.Request(data=True)))
        assert (r.success, r.message) == (True, other)
    finally:
        p.kill()
        p.wait()


@needs_standalone
def test_malformed_request_is_dropped_with_a_warning_and_the_service_keeps_serving(rt, capfd):
    from tsquad_msgs_py.srv import GetParameters
    from tsquad_msgs_py.standalone import service as S
    with pytest.raises(ValueError, match="GetParameters_Request"):
        S.unwrap("rcl_interfaces/srv/GetParameters_Request", b"\x00\x01\x00\x00" + b"\x07" * 3)
    good = S.wrap("rcl_interfaces/srv/GetParameters_Request", 5, 9, GetParameters.Request(names=["abc"])).serialize()
    with pytest.raises(ValueError, match="GetParameters_Request"):          # cut inside the sequence length
        S.unwrap("rcl_interfaces/srv/GetParameters_Request", good[:22])
    assert S.unwrap("rcl_interfaces/srv/GetParameters_Request", good)[:2] == (5, 9)
    node = rt.Node("robust")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)                       # starts the parameter services
    srv = next(s for s in node._impl.services if s.service_name == "/robust/get_parameters")
    assert srv._decode(good[:22]) is None
    assert "service /robust/get_parameters: dropped a sample" in capfd.readouterr().err
    cli = node.create_client(GetParameters, "/robust/get_parameters")
    assert cli.wait_for_service(5.0)
    fut = cli.call_async(GetParameters.Request(names=["use_sim_time"]))
    ex.spin_until_future_complete(fut, 5.0)
    assert [v.type for v in fut.result().values] == [1]


def test_blocking_call_while_another_thread_spins(rt):
    import threading

    from tsquad_msgs_py.srv import SetBool
    node = rt.Node("threaded")
    node.create_service(SetBool, "~/arm", lambda q, r: fill(r, success=q.data, message="spun elsewhere"))
    cli = node.create_client(SetBool, "/threaded/arm")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    stop = threading.Event()
    t = threading.Thread(target=lambda: [ex.spin_once(0.05) for _ in iter(stop.is_set, True)], daemon=True)
    t.start()
    try:
        assert cli.wait_for_service(timeout_sec=5.0)
        r = cli.call(SetBool.Request(data=True), timeout_sec=5.0)
        assert (r.success, r.message) == (True, "spun elsewhere")
    finally:
        stop.set()
        t.join(5)
