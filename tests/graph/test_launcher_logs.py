"""What the launcher reads back from node logs into metrics.json."""


def test_malformed_counts_per_topic_from_the_shutdown_diagnostic():
    from tsquad_bringup.graph.collect import malformed_counts
    log = ("[INFO] [1.0] [quad1.controller]: PDC-LQR with 9 local models\n"
           "[WARN] [2.0] [quad1.controller]: input diagnostics: dropped malformed samples: /quad1/odom: 12 "
           "(last: nav_msgs/msg/Odometry: field 'header.frame_id': string is not valid UTF-8 at byte 20); "
           "/quad1/reference: 3 (last: trailing junk: 9 bytes)\n")
    assert malformed_counts(log) == {"/quad1/odom": 12, "/quad1/reference": 3}
    assert malformed_counts("[INFO] [1.0] [quad1.controller]: clean run\n") == {}


def test_a_launch_leaves_the_callers_runtime_choice_as_it_was(tmp_path, monkeypatch, capsys):
    """The launcher sets $TSQUAD_RUNTIME for its monitor and children; a later init() in an embedding
    process (the pytest process here) must not inherit it (the CI failure of 2026-12-15: every rclpy test
    after the fault flight was steered to 'standalone')."""
    import os

    from tsquad_bringup.launcher import LaunchOptions, run_launch
    monkeypatch.delenv("TSQUAD_RUNTIME", raising=False)
    assert run_launch(LaunchOptions("no_such_scenario", runtime="standalone", out=str(tmp_path))) == 2
    assert "TSQUAD_RUNTIME" not in os.environ
    monkeypatch.setenv("TSQUAD_RUNTIME", "auto")
    assert run_launch(LaunchOptions("no_such_scenario", runtime="standalone", out=str(tmp_path))) == 2
    assert os.environ["TSQUAD_RUNTIME"] == "auto"


def test_a_launch_on_another_runtime_than_the_process_is_bound_to_is_refused(tmp_path, capsys):
    import tsquad_msgs_py.msg as msg
    from tsquad_bringup.launcher import LaunchOptions, run_launch
    bound = msg.bind()
    other = "standalone" if bound == "rclpy" else "rclpy"
    if other == "rclpy":
        from tsquad_msgs_py import select
        try:
            select.resolve("rclpy")
        except (RuntimeError, ValueError):
            # without rclpy the launcher refuses earlier, naming the missing runtime: still exit 2
            assert run_launch(LaunchOptions("x", runtime="rclpy", out=str(tmp_path))) == 2
            return
    assert run_launch(LaunchOptions("x", runtime=other, out=str(tmp_path))) == 2
    err = capsys.readouterr().err
    assert f"bound to the {bound!r} runtime" in err and f"--runtime {other}" in err


def test_a_bad_ros_domain_id_is_refused_before_anything_starts(tmp_path, monkeypatch, capsys):
    """ROS 2's range is 0..232: 233 used to surface as a traceback (and a NameError in the
    launcher's own handler) after the hosts were set up."""
    from tsquad_bringup.launcher import LaunchOptions, run_launch
    monkeypatch.setenv("ROS_DOMAIN_ID", "233")
    assert run_launch(LaunchOptions("x", out=str(tmp_path))) == 2
    err = capsys.readouterr().err
    assert "ROS_DOMAIN_ID must be in 0..232, got 233" in err and "Traceback" not in err
    assert not (tmp_path / "logs").exists() or not list((tmp_path / "logs").glob("*.log"))


def test_node_processes_get_one_blas_thread_unless_the_user_chose(monkeypatch):
    """child_env: numpy's BLAS starts no worker pool in a node process (its algebra is 12 x 12); a
    user's own setting is kept."""
    import os
    import subprocess
    import sys

    import pytest

    from tsquad_bringup.graph.processes import BLAS_THREAD_VARS, child_env
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: a BLAS pool would be one thread either way")
    for var in BLAS_THREAD_VARS:
        monkeypatch.delenv(var, raising=False)
    code = "import os, numpy; print(len(os.listdir('/proc/self/task')))"

    def threads(env):
        return int(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                  check=True).stdout)
    env = child_env("standalone")
    assert all(env[v] == "1" for v in BLAS_THREAD_VARS)
    assert threads(env) < threads({k: v for k, v in env.items() if k not in BLAS_THREAD_VARS})
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    assert child_env("standalone")["OPENBLAS_NUM_THREADS"] == "2"


def test_prepare_returns_a_flight_and_leaves_the_environment_alone(tmp_path, monkeypatch):
    """``prepare`` gives the nodes their environment as a mapping and says what the launcher's own
    process needs (``own_env``, set for the run only); ``os.environ`` is untouched, even with a
    runtime choice other than the launch's and no DDS configuration set."""
    import os

    from tsquad_bringup.graph.flight import Flight
    from tsquad_bringup.graph.prepare import prepare
    from tsquad_bringup.launcher import LaunchOptions
    from tsquad_msgs_py import LOOPBACK_CONFIG
    runtime = os.environ["TSQUAD_RUNTIME"]            # the runtime under test (tests/graph/conftest.py)
    monkeypatch.setenv("TSQUAD_RUNTIME", "auto")
    monkeypatch.delenv("CYCLONEDDS_URI")
    before = dict(os.environ)
    f = prepare(LaunchOptions("x", followers=2, duration=1.0, runtime=runtime, out=str(tmp_path), quiet=True))
    assert dict(os.environ) == before
    assert isinstance(f, Flight) and f.runtime == runtime and f.sc.n == 2 and f.duration == 1.0
    loopback = "file://" + LOOPBACK_CONFIG
    assert f.env["TSQUAD_RUNTIME"] == runtime and f.env["CYCLONEDDS_URI"] == loopback
    assert f.own_env == {"TSQUAD_RUNTIME": runtime, "CYCLONEDDS_URI": loopback}


def test_prepare_raises_naming_the_bad_input(tmp_path):
    import os

    import pytest

    from tsquad_bringup.graph.flight import EXIT_BAD_INPUT, LaunchError
    from tsquad_bringup.graph.prepare import prepare
    from tsquad_bringup.launcher import LaunchOptions
    with pytest.raises(LaunchError, match="no_such_scenario") as exc:
        prepare(LaunchOptions("no_such_scenario", runtime=os.environ["TSQUAD_RUNTIME"], out=str(tmp_path)))
    assert exc.value.code == EXIT_BAD_INPUT == 2


def test_the_environment_of_a_run_is_restored_whatever_the_run_changed(monkeypatch):
    """``scoped_environ``: the overrides hold inside; afterwards a variable the block set, changed or
    removed (the hosts' DDS configuration under --hosts netns) is as it was."""
    import os

    from tsquad_bringup.graph.processes import scoped_environ
    monkeypatch.setenv("TSQ_TEST_KEPT", "a")
    monkeypatch.setenv("TSQ_TEST_GONE", "b")
    monkeypatch.delenv("TSQ_TEST_NEW", raising=False)
    with scoped_environ({"TSQ_TEST_KEPT": "override"}):
        assert os.environ["TSQ_TEST_KEPT"] == "override"
        os.environ["TSQ_TEST_NEW"] = "c"
        del os.environ["TSQ_TEST_GONE"]
    assert os.environ["TSQ_TEST_KEPT"] == "a" and os.environ["TSQ_TEST_GONE"] == "b"
    assert "TSQ_TEST_NEW" not in os.environ
