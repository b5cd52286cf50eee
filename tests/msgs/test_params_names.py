import pytest

from tsquad_msgs_py import names, params, rosargs


def test_rosargs_parse_everything(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    a: 1\n")
    ra, rest = rosargs.parse(["prog", "--runtime", "standalone", "pos", "--ros-args", "-r", "__ns:=/quad1",
                              "-r", "__node:=dyn2", "-r", "odom:=state", "-p", "rate_hz:=500.0",
                              "-p", "dyn2:flag:=true", "--params-file", str(f), "--", "tail"])
    assert rest == ["prog", "pos", "tail"] and ra.runtime == "standalone"
    assert ra.node_remap("__ns", "x") == "/quad1" and ra.node_remap("__node", "x") == "dyn2"
    assert (None, "odom", "state") in ra.remaps
    assert ("param", None, "rate_hz", 500.0) in ra.param_sources
    assert ("param", "dyn2", "flag", True) in ra.param_sources
    assert ("file", str(f)) in ra.param_sources


def test_malformed_rules_are_errors():
    with pytest.raises(rosargs.RosArgsError, match="rate_hz"):
        rosargs.parse(["--ros-args", "-p", "rate_hz=5"])
    with pytest.raises(rosargs.RosArgsError, match="needs an argument"):
        rosargs.parse(["--ros-args", "-r"])


def test_params_file_matching_and_precedence(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(
        "/**:\n  ros__parameters:\n    rate_hz: 100.0\n    common: x\n"
        "/quad1/dynamics:\n  ros__parameters:\n    rate_hz: 1000.0\n    gains: {kp: 2.0, kd: [1, 2]}\n"
        "/quad2/dynamics:\n  ros__parameters:\n    rate_hz: 7.0\n"
        "quad1:\n  controller:\n    ros__parameters:\n      k: 3\n")
    src = [("file", str(f)), ("param", None, "common", "cli")]
    o = params.overrides_for("/quad1/dynamics", "dynamics", src)
    assert o["rate_hz"][0] == 1000.0 and o["gains.kp"][0] == 2.0 and o["gains.kd"][0] == [1, 2]
    assert o["common"][0] == "cli"
    assert params.overrides_for("/quad1/controller", "controller", src)["k"][0] == 3
    assert params.overrides_for("/other", "other", src)["rate_hz"][0] == 100.0
    assert params.node_matches("/**/dynamics", "/a/b/dynamics")
    assert not params.node_matches("/*/dynamics", "/a/b/dynamics")


def test_bad_params_file(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("/**:\n  ros__parameters: [1, 2]\n")
    # the runtime reads params files with the project's one reader: its error names file and entry
    from tsquad_msgs_py.params_file import ConfigError
    with pytest.raises(ConfigError, match=r"bad\.yaml: /\*\*\.ros__parameters: must be a mapping"):
        params.load_params_file(str(f))


def test_coerce_and_type_errors_name_the_parameter():
    assert params.coerce("rate", params.ParameterType.DOUBLE, 5) == 5.0
    assert params.coerce("v", params.ParameterType.DOUBLE_ARRAY, [1, 2]) == [1.0, 2.0]
    with pytest.raises(params.ParameterTypeError, match="'rate_hz'.*double.*string"):
        params.coerce("rate_hz", params.ParameterType.DOUBLE, "fast", "command line -p")
    with pytest.raises(params.ParameterTypeError, match="'flag'"):
        params.coerce("flag", params.ParameterType.BOOL, 1)


def test_name_expansion_and_remap():
    assert names.expand_topic_name("odom", "dyn", "/quad1") == "/quad1/odom"
    assert names.expand_topic_name("~/debug", "dyn", "/quad1") == "/quad1/dyn/debug"
    assert names.expand_topic_name("/clock", "dyn", "/quad1") == "/clock"
    assert names.expand_topic_name("odom", "dyn", "/") == "/odom"
    rules = [(None, "odom", "state"), ("other", "cmd", "/x")]
    assert names.remap_topic("/quad1/odom", "dyn", "/quad1", rules) == "/quad1/state"
    assert names.remap_topic("/quad1/cmd", "dyn", "/quad1", rules) == "/quad1/cmd"
    with pytest.raises(names.InvalidNameError):
        names.expand_topic_name("bad topic", "n", "/")
    with pytest.raises(names.InvalidNameError):
        names.validate_node_name("1abc")


def test_what_a_node_is_given_is_its_own_copy(tmp_path):
    """The launcher asks for every node's parameters from the parsed files kept in memory; a caller
    that changes what it got must not change what the next node is given."""
    from tsquad_msgs_py.params_file import node_parameters, read_params_file
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    start: [1.0, 2.0]\n"
                 "/quad1/dynamics:\n  ros__parameters:\n    rate_hz: 7.0\n")
    a = node_parameters([f], "/quad1/dynamics")
    assert a == {"start": [1.0, 2.0], "rate_hz": 7.0}
    a["start"].append(3.0)
    a["rate_hz"] = 0.0
    assert node_parameters([f], "/quad2/dynamics") == {"start": [1.0, 2.0]}
    b = read_params_file(f, "/quad1/dynamics")
    assert b == {"start": [1.0, 2.0], "rate_hz": 7.0}
    b["start"].clear()
    assert node_parameters([f], "quad1/dynamics")["start"] == [1.0, 2.0]
