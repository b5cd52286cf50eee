"""Loopback-only configuration in force, runtime selection, and the topic CLI (all in child processes)."""
import os
import re
import subprocess
import sys
import textwrap

import pytest

from tsquad_msgs_py import LOOPBACK_CONFIG, select

HERE = os.path.dirname(os.path.abspath(__file__))


def run_py(code, env_update=None, timeout=30, args=()):
    env = dict(os.environ)
    for k, v in (env_update or {}).items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_default_config_is_loopback_and_locators_are_loopback(tmp_path):
    # child A: a runtime node with CYCLONEDDS_URI unset -> must pick the packaged loopback file
    a = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import os, sys
        from tsquad_msgs_py import runtime as rt
        rt.init([])
        n = rt.Node("loopy")
        if rt.get_runtime_name() == "standalone":
            guid = n.context.participant.guid
        else:   # rclpy: the participant GUID is the prefix of any of its endpoints' GIDs
            import uuid
            pub = n.create_publisher(__import__("tsquad_msgs_py.msg", fromlist=["x"]).String, "loopy", 1)
            # the graph learns of the node's own publisher asynchronously: poll it, with a deadline
            import time
            deadline, infos = time.monotonic() + 10, []
            while not infos and time.monotonic() < deadline:
                infos = n.get_publishers_info_by_topic("/loopy")
                if not infos:
                    time.sleep(0.01)
            if not infos:
                sys.exit("the rclpy graph never listed the node's own publisher on /loopy")
            gid = infos[0].endpoint_gid
            guid = uuid.UUID(bytes=bytes(gid[:12]) + bytes([0, 0, 1, 0xc1]))
        print(os.environ["CYCLONEDDS_URI"], guid, flush=True)
        sys.stdin.readline()
        """)], env={k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"},
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        uri, guid = a.stdout.readline().split()
        assert uri == "file://" + LOOPBACK_CONFIG
        # child B: loopback config + discovery tracing; logs the locators A advertises in SPDP
        trace = tmp_path / "trace.log"
        uri_b = f"file://{LOOPBACK_CONFIG},<CycloneDDS><Domain><Tracing><Category>config,discovery</Category>" \
                f"<OutputFile>{trace}</OutputFile></Tracing></Domain></CycloneDDS>"
        b = run_py("""
            import time, uuid, sys
            from cyclonedds.domain import DomainParticipant
            from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsParticipant
            from cyclonedds.core import WaitSet, ReadCondition, SampleState, ViewState, InstanceState
            dp = DomainParticipant(int(__import__('os').environ['ROS_DOMAIN_ID']))
            r = BuiltinDataReader(dp, BuiltinTopicDcpsParticipant)
            ws = WaitSet(dp); ws.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
            end = time.monotonic() + 10
            while time.monotonic() < end:
                if any(str(s.key) == sys.argv[1] for s in r.read(100)):
                    print("SEEN"); break
                ws.wait(100_000_000)
            """, {"CYCLONEDDS_URI": uri_b}, args=(guid,))
        assert "SEEN" in b.stdout, b.stderr
        log = trace.read_text()
        assert "selected interfaces: lo" in log
        prefix = guid.replace("-", "")[:8].lstrip("0")
        spdp = [ln for ln in log.splitlines() if "SPDP" in ln and " NEW " in ln and prefix in ln]
        assert spdp, "no SPDP record of the runtime participant in the trace"
        addrs = re.findall(r"udp/([0-9.]+):\d+", " ".join(spdp))
        assert addrs and all(x.startswith("127.") for x in addrs), addrs
    finally:
        a.stdin.close()
        a.wait(timeout=10)


def test_explicit_cyclonedds_uri_is_respected():
    r = run_py("""
        import os
        from tsquad_msgs_py.standalone.config import ensure_cyclonedds_uri
        print(ensure_cyclonedds_uri())""", {"CYCLONEDDS_URI": "file://" + LOOPBACK_CONFIG + "#mine"})
    assert r.stdout.strip().endswith("#mine")


@pytest.mark.parametrize("env,expected", [("standalone", "standalone"),
                                          ("auto", "rclpy" if select.rclpy_available() else "standalone")])
def test_runtime_from_env(env, expected):
    r = run_py("""
        from tsquad_msgs_py import runtime as rt
        from tsquad_msgs_py import msg
        rt.init([]); print(rt.get_runtime_name(), msg.RUNTIME); rt.shutdown()""", {"TSQUAD_RUNTIME": env})
    assert r.stdout.split() == [expected, expected], r.stderr


def test_runtime_flag_and_bad_values():
    r = run_py("""
        import sys
        from tsquad_msgs_py import select
        print(select.requested(argv=["x", "--runtime", "standalone", "--ros-args", "--runtime", "zzz"]))""")
    assert r.stdout.strip() == "standalone"
    r = run_py("from tsquad_msgs_py import runtime as rt; rt.init([])", {"TSQUAD_RUNTIME": "bogus"})
    assert r.returncode != 0 and "bogus" in r.stderr
    if not select.rclpy_available():
        r = run_py("from tsquad_msgs_py import runtime as rt; rt.init([], runtime='rclpy')",
                   {"TSQUAD_RUNTIME": "rclpy"})
        assert r.returncode != 0 and "rclpy is not importable" in r.stderr


def test_init_override_conflicting_with_bound_messages_is_explained():
    # importing binds nothing (the message module binds on first use); once the classes are the
    # standalone ones, init() for rclpy must refuse and say why
    r = run_py("""
        from tsquad_msgs_py import msg, runtime as rt
        msg.Odometry
        try:
            rt.init([], runtime='rclpy')
        except RuntimeError as e:
            print('ERR', e)""", {"TSQUAD_RUNTIME": "standalone"})
    assert "ERR" in r.stdout
    if select.rclpy_available():
        assert "bound to the 'standalone' runtime" in r.stdout


@pytest.mark.skipif(not select.rclpy_available(), reason="rclpy is not importable on this machine (no ROS 2 Jazzy)")
def test_same_api_on_rclpy():
    r = run_py("""
        from tsquad_msgs_py import runtime as rt
        from tsquad_msgs_py.msg import String
        rt.init([])
        n = rt.Node("api"); got = []
        n.create_subscription(String, "chatter", lambda m: got.append(m.data), 10)
        p = n.create_publisher(String, "chatter", 10)
        n.declare_parameter("rate_hz", 1000.0, "physics rate")
        fut = rt.Future(); n.create_timer(0.01, lambda: (p.publish(String(data="x")), got and fut.set_result(1)))
        ex = rt.SingleThreadedExecutor(); ex.add_node(n); ex.spin_until_future_complete(fut, timeout_sec=5)
        print(rt.get_runtime_name(), fut.done(), n.get_parameter("rate_hz").value)""", {"TSQUAD_RUNTIME": "rclpy"})
    assert r.stdout.split() == ["rclpy", "True", "1000.0"], r.stderr


def test_topic_cli_list_and_echo():
    p = subprocess.Popen([sys.executable, os.path.join(HERE, "peer.py"), "chatter", "--ros-args", "-r", "__ns:=/quad7"],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().startswith("READY")
        cli = [sys.executable, "-m", "tsquad_bringup.cli.topic", "topic"]
        out = subprocess.run(cli + ["echo", "/quad7/chatter", "--once", "--timeout", "10"],
                             capture_output=True, text=True, timeout=30)
        assert out.returncode == 0, out.stderr
        assert out.stdout == "data: hello\n---\n"
        out = subprocess.run(cli + ["list", "-t"], capture_output=True, text=True, timeout=30)
        assert "/quad7/chatter [std_msgs/msg/String]" in out.stdout.splitlines()
    finally:
        p.kill()
        p.wait()


def test_echo_format_matches_ros2():
    from tsquad_msgs_py.echo_format import message_to_yaml
    from tsquad_msgs_py.msg import PoseStamped
    m = PoseStamped()
    m.header.frame_id = "odom"
    m.pose.position.x = 1.5
    text = message_to_yaml(m)
    assert text.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: odom\npose:\n"
                           "  position:\n    x: 1.5\n")
    assert "  orientation:\n    x: 0.0\n    y: 0.0\n    z: 0.0\n    w: 1.0\n" in text


def test_auto_falls_back_when_rclpy_is_on_the_path_but_broken(tmp_path):
    """rclpy found by find_spec but its C extension cannot load (PYTHONPATH set, setup.bash not sourced)."""
    (tmp_path / "rclpy").mkdir()
    (tmp_path / "rclpy" / "__init__.py").write_text(
        "raise ImportError('librcl_action.so: cannot open shared object file: No such file or directory')\n")
    path = str(tmp_path) + os.pathsep + os.environ.get("PYTHONPATH", "")
    r = run_py("""
        from tsquad_msgs_py import runtime as rt
        rt.init([]); print(rt.get_runtime_name()); rt.shutdown()""", {"TSQUAD_RUNTIME": "auto", "PYTHONPATH": path})
    assert r.stdout.split() == ["standalone"], r.stderr
    assert "cannot be imported" in r.stderr and "librcl_action.so" in r.stderr
    r = run_py("from tsquad_msgs_py import runtime as rt; rt.init([], runtime='rclpy')",
               {"TSQUAD_RUNTIME": "rclpy", "PYTHONPATH": path})
    assert r.returncode != 0 and "rclpy is not importable: ImportError: librcl_action.so" in r.stderr
