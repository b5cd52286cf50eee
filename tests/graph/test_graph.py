"""The formation as separate processes: the x case with 3 followers, on the standalone runtime
(and on rclpy when importable), asserting the formation metrics, ``agreement`` and the recording.

Tolerances (stated): radial and adjacent-spacing RMS < 5 cm and min separation > 1 m (the
offline 1 kHz simulator gives ~0.3 cm / ~1 cm / 1.49 m over the same 15 s); ``agreement``
< 5 mm RMS (on the lock-step clock it is ~2e-5 m: the graph computes what the offline graph
simulation computes); no late clock steps; every process gone afterwards.
"""
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

DURATION = 15.0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not alive
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False


def _bound_runtime():
    """The runtime tsquad_msgs_py.msg is bound to in this pytest process (None: not imported yet)."""
    mod = sys.modules.get("tsquad_msgs_py.msg")
    return getattr(mod, "RUNTIME", None)


def _launch(tmp, runtime):
    out = tmp / f"out_{runtime}"
    rec = tmp / f"run_{runtime}.mcap"
    if _bound_runtime() in (None, runtime) and os.environ.get("TSQUAD_RUNTIME") in (None, "auto", runtime):
        from tsquad_bringup.launcher import LaunchOptions, run_launch
        code = run_launch(LaunchOptions("x", ops="original", followers=3, duration=DURATION, runtime=runtime,
                                        record=str(rec), out=str(out), real_time_factor=1.0, quiet=True,
                                        composition="none"))
        return code, out, rec
    # the messages of a process are bound to one runtime (tsquad_msgs_py.msg is imported once):
    # the launch on the other runtime is its own process
    r = subprocess.run([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x", "--ops",
                        "original", "--followers", "3", "--duration", str(DURATION), "--runtime", runtime,
                        "--record", str(rec), "--out", str(out), "--real-time-factor", "1.0",
                        "--composition", "none"],
                       env=dict(os.environ, TSQUAD_RUNTIME=runtime), stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        print(r.stderr[-4000:], file=sys.stderr)
    return r.returncode, out, rec


@pytest.fixture(scope="module")
def standalone_run(tmp_path_factory):
    return _launch(tmp_path_factory.mktemp("graph"), "standalone")


def _check_run(code, out, rec):
    assert code == 0, (out / "logs").iterdir() and [p.read_text()[-2000:] for p in (out / "logs").glob("*.log")]
    m = json.loads((out / "metrics.json").read_text())
    assert m["radial_error_rms_m"] < 0.05
    assert m["spacing_error_rms_m"] < 0.05
    assert m["min_separation_m"] > 1.0
    assert m["leader_tracking_rms_m"] < 0.15
    assert m["agreement"] < 0.005, m["agreement"]
    assert m["agreement_samples"] == int(DURATION * 100) + 1
    # a step later than lockstep_timeout_s (1 s of wall time) can happen on a loaded CI machine;
    # each one costs determinism (mm of agreement), which the agreement bound covers
    assert m["late_clock_steps"] <= 2
    # the flight's wall time is the clock's, first step to last (not the clock process's exit after it:
    # that added 0.2 s at 8 vehicles and 3 s at 16 on a loaded VM, and read as a slower flight)
    clock_log = (out / "logs" / "clock.log").read_text()
    clock_wall = float(re.findall(r"done: [\d.]+ s sim in ([\d.]+) s wall", clock_log)[-1])
    assert abs(m["flight_wall_s"] - clock_wall) < 0.1, (m["flight_wall_s"], clock_wall)
    assert m["processes"] == 14
    assert (out / "graph_formation.png").is_file() and (out / "trajectories.csv").is_file()
    pids = json.loads((out / "logs" / "pids.json").read_text())
    assert len(pids) == 14 and not [n for n, p in pids.items() if _alive(p)]
    chain = ["clock", "markers"] + [f"quad{k}_{n}" for k in range(4) for n in ("dynamics", "controller")]
    _check_thread_priority(out, chain,
                           ["quad0_leader"] + [f"quad{k}_formation" for k in range(1, 4)])
    return m


def _configured_priority(kind: str) -> int:
    """``thread_priority`` as config/nodes/<kind>.yaml gives a node of that kind (the one params reader)."""
    from tsquad_msgs_py.params_file import config_dir, read_params_file
    return int(read_params_file(config_dir() / "nodes" / f"{kind}.yaml", f"/quad1/{kind}")["thread_priority"])


#: the node kinds in each chain process of the logs (a vehicle's composed process: plant and controller)
_KINDS = {"clock": ["clock"], "markers": ["markers"], "composed": ["dynamics", "controller"]}


def _check_thread_priority(out, chain, others):
    """The lock-step chain's processes (plants, controllers, the clock, the markers' fleet summary) took the
    thread_priority of
    config/nodes once loaded (a vehicle's process: its plant's and controller's), each saying so
    once: SCHED_FIFO, or why not (docs/runtime.md); no other process asked for it."""
    for name in chain:
        kinds = _KINDS.get(name.split("_")[0]) or [name.rsplit("_", 1)[1]]
        want = max(_configured_priority(k) for k in kinds)
        said = re.findall(r"thread_priority (\d+): (.*)", (out / "logs" / f"{name}.log").read_text())
        assert len(said) == 1 and int(said[0][0]) == want > 0, (name, want, said)
        assert said[0][1] == "callbacks run under SCHED_FIFO" or "not permitted" in said[0][1], (name, said)
    for name in others:
        assert "thread_priority" not in (out / "logs" / f"{name}.log").read_text(), name


@pytest.mark.standalone_only
@pytest.mark.timeout(240)
def test_x_formation_as_processes_standalone(standalone_run):
    _check_run(*standalone_run)


@pytest.mark.standalone_only
@pytest.mark.timeout(60)
def test_recording_is_ros2_mcap(standalone_run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    _, _, rec = standalone_run
    with open(rec, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        assert r.get_header().profile == "ros2"       # the MCAP header names the ros2 profile
        s = r.get_summary()
        counts = {c.topic: s.statistics.channel_message_counts[c.id] for c in s.channels.values()}
        schemas = {c.topic: s.schemas[c.schema_id] for c in s.channels.values()}
        for k in range(4):
            assert counts[f"/quad{k}/odom"] == int(DURATION * 100) + 1
            assert counts[f"/quad{k}/cmd_wrench"] >= int(DURATION * 100)
        assert schemas["/quad0/odom"].name == "nav_msgs/msg/Odometry" and schemas["/quad0/odom"].encoding == "ros2msg"
        assert all(c.message_encoding == "cdr" for c in s.channels.values())
        seen = 0
        for _, ch, msg, dec in r.iter_decoded_messages(topics=["/quad2/odom"]):
            assert dec.header.frame_id == "map" and dec.child_frame_id == "quad2/base_link"
            seen += 1
        assert seen == int(DURATION * 100) + 1


def _rclpy_available():
    try:
        import rclpy  # noqa: F401
        return True
    except ImportError:
        return False


@pytest.mark.timeout(300)
@pytest.mark.skipif(not _rclpy_available(), reason="rclpy is not importable (source ROS 2 Jazzy's setup.bash "
                    "to run the graph on rclpy); the standalone runtime variant ran instead")
def test_x_formation_as_processes_rclpy(tmp_path):
    _check_run(*_launch(tmp_path, "rclpy"))


@pytest.mark.timeout(240)
def test_default_layout_starts_each_vehicle_where_the_scenario_puts_it(tmp_path):
    """One process per vehicle (the default) on the runtime under test: each composed dynamics node
    starts at its scenario position and each formation node is its follower (node arguments given
    in-process; rclpy ignored them without a leading --ros-args, and every vehicle started at the
    origin). The thesis x case then flies as one process per node does: ring distance 1.5 m."""
    from tsquad_bringup.graph.fleet import DEFAULT_COMPOSITION
    from tsquad_bringup.launcher import LaunchOptions, run_launch
    out = tmp_path / "out"
    code = run_launch(LaunchOptions("x", ops="original", followers=3, duration=5.0,
                                    runtime=os.environ["TSQUAD_RUNTIME"], out=str(out), real_time_factor=1.0,
                                    quiet=True))
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["composition"] == DEFAULT_COMPOSITION == "vehicle" and m["processes"] == 6
    assert m["min_separation_m"] > 1.0                     # 1.49 m offline; all at the origin: 0
    assert m["agreement"] < 0.005, m["agreement"]
    for k in range(1, 4):
        assert f"follower {k}/3" in (out / "logs" / f"composed_{k}.log").read_text()
    # unrecorded: measured from the nodes' records (each plant's state at every tick, each formation or
    # leader node's 50 Hz references), not from their topics
    assert m["agreement_samples"] == int(5.0 * 100) + 1
    from tsquad_dynamics.state_record import ROW
    for k in range(4):
        assert (out / "logs" / f"quad{k}_state.bin").stat().st_size == (int(5.0 * 100) + 1) * ROW.itemsize
        assert (out / "logs" / f"quad{k}_reference.bin").stat().st_size >= int(5.0 * 50) * ROW.itemsize
    # a vehicle's process (plant, controller, formation) takes the priority once, for all of them
    _check_thread_priority(out, ["clock", "markers"] + [f"composed_{k}" for k in range(4)], [])


@pytest.mark.long_flight
@pytest.mark.standalone_only
@pytest.mark.timeout(120)
def test_ctrl_c_stops_every_node_exit_130(tmp_path):
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x", "--duration",
                          "60", "--runtime", "standalone", "--out", str(out), "--record", str(tmp_path / "k.mcap")],
                         stderr=subprocess.PIPE, text=True)
    for line in p.stderr:                        # event: the launcher says the clock started
        if "starting the clock" in line:
            break
    else:
        pytest.fail("launcher ended before the clock started: " + str(p.wait()))
    mcap_size = 0
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and mcap_size < 20_000:  # recorded data reaches the disk as it goes
        p.stderr.readline()
        mcap_size = (tmp_path / "k.mcap").stat().st_size
    p.send_signal(signal.SIGINT)
    p.stderr.read()
    assert p.wait(timeout=30) == 130
    pids = json.loads((out / "logs" / "pids.json").read_text())
    assert not [n for n, pid in pids.items() if _alive(pid)]
    assert mcap_size >= 20_000


@pytest.mark.long_flight
@pytest.mark.standalone_only
@pytest.mark.timeout(120)
def test_a_failing_node_gives_exit_code_1(tmp_path):
    """A node without a respawn policy dying mid-flight, no fault having caused it: the launcher
    counts a crash, stops the rest and exits 1 (a node with respawn, e.g. a formation node, would be
    started again: docs/faults.md)."""
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x", "--duration",
                          "60", "--runtime", "standalone", "--out", str(out), "--composition", "none"],
                         stderr=subprocess.PIPE, text=True)
    for line in p.stderr:
        if "starting the clock" in line:
            break
    pids = json.loads((out / "logs" / "pids.json").read_text())
    os.kill(pids["/quad2/dynamics"], signal.SIGKILL)
    err = p.stderr.read()
    assert p.wait(timeout=30) == 1
    assert "/quad2/dynamics died" in err and "no fault caused it" in err
    assert not [n for n, pid in pids.items() if _alive(pid)]


@pytest.mark.long_flight
@pytest.mark.standalone_only
@pytest.mark.timeout(120)
def test_sigkilled_launcher_leaves_no_orphans_and_a_readable_recording(tmp_path):
    """Even SIGKILL of the launcher: children get SIGTERM (parent-death signal) and the MCAP
    written so far is readable by a streaming reader (chunks are flushed as it goes)."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    out, rec = tmp_path / "out", tmp_path / "k.mcap"
    p = subprocess.Popen([sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x", "--duration",
                          "60", "--runtime", "standalone", "--out", str(out), "--record", str(rec)],
                         stderr=subprocess.PIPE, text=True)
    for line in p.stderr:
        if "starting the clock" in line:
            break
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and (not rec.exists() or rec.stat().st_size < 50_000):
        p.stderr.readline()
    p.kill()
    p.wait(timeout=10)
    pids = json.loads((out / "logs" / "pids.json").read_text())
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and [n for n, pid in pids.items() if _alive(pid)]:
        time.sleep(0.1)   # polling for the children's exit (there is no event for another process's death)
    assert not [n for n, pid in pids.items() if _alive(pid)]
    n = 0
    try:
        for r in StreamReader(open(rec, "rb")).records:
            n += isinstance(r, Message)
    except Exception:   # the summary section is missing: the stream ends early
        pass
    assert n > 500
