"""Bad configuration stops with an error naming the file and the field."""
import re
from pathlib import Path

import pytest

from tsquad_controller.pdc import load_controller_config
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import load_quad_params
from tsquad_msgs_py.params_file import ConfigError, config_dir


def _edit(tmp_path: Path, name: str, pattern: str, repl: str) -> Path:
    text = (config_dir() / name).read_text()
    new, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert n == 1, pattern
    out = tmp_path / Path(name).name
    out.write_text(new)
    return out


@pytest.mark.parametrize("pattern,repl,field,words", [
    (r"^\s*mass_kg:.*$", "", "quad.mass_kg", "missing"),
    (r"mass_kg: 0.486", "mass_kg: -0.486", "quad.mass_kg", "> 0"),
    (r"Ix_kgm2: 4.856e-3", "Ix_kgm2: .nan", "quad.Ix_kgm2", "finite"),
    (r"thrust_factor_b: 2.923e-5", "thrust_factor_b: lots", "quad.thrust_factor_b", "number"),
    (r"omega_max_rad_s: 404.0", "omega_max_rad_s: 150.0", "quad.omega_max_rad_s", "hover"),
    (r"g_m_s2: 9.81", "g_m_s2: 9.81\n      gravity: 9.81", "quad.gravity", "unknown"),
])
def test_bad_quadrotor_file(tmp_path, pattern, repl, field, words):
    path = _edit(tmp_path, "quadrotor.yaml", pattern, repl)
    with pytest.raises(ConfigError) as err:
        load_quad_params(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: {field}:"), msg
    assert words in msg


@pytest.mark.parametrize("pattern,repl,field", [
    (r"dphi:   \[0.562, 0.0,", "dphi:   [0.0,", "ops.dphi"),                 # wrong length
    (r"sigma_psi:   \[0.1745,", "sigma_psi:   [-0.1745,", "ops.sigma_psi"),  # negative σ
    (r"theta:  \[0.0,", "theta:  [.nan,", "ops.theta"),
])
def test_bad_operating_points(tmp_path, pattern, repl, field):
    path = _edit(tmp_path, "ops/original.yaml", pattern, repl)
    with pytest.raises(ConfigError, match=re.escape(f"{path}: {field}:")):
        load_operating_points(path)


def test_bad_controller_shape(tmp_path):
    path = _edit(tmp_path, "controller.yaml", r"R_diag: \[1.0, ", "R_diag: [")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: controller.R_diag: expected shape 4")):
        load_controller_config(path)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_quad_params(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters: [1, 2\n")
    with pytest.raises(ConfigError, match=f"{bad}: not valid YAML"):
        load_quad_params(bad)
    plain = tmp_path / "plain.yaml"
    plain.write_text("quad:\n  mass_kg: 1\n")
    with pytest.raises(ConfigError, match="ros__parameters"):
        load_quad_params(plain)


def test_bare_file_name_resolves_in_config_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)          # far from the repository's config/
    assert load_quad_params("quadrotor.yaml") == load_quad_params("quadrotor")
    assert load_operating_points("uniform.yaml").name == "uniform"


def test_a_params_file_as_launch_ros_writes_it_reads_as_rcl_reads_it(tmp_path):
    # launch_ros gives a launch file's Node parameters as a file written by yaml.dump: lists as tuples
    import yaml

    from tsquad_msgs_py.params_file import node_parameters
    f = tmp_path / "launch_params_x"
    f.write_text(yaml.dump({"/quad1/dynamics": {"ros__parameters": {"initial_position": (0.5, -1.4, 2.0),
                                                                     "plant": "ts"}}}))
    assert "!!python/tuple" in f.read_text()
    assert node_parameters([f], "/quad1/dynamics") == {"initial_position": [0.5, -1.4, 2.0], "plant": "ts"}
    f.write_text("/**:\n  ros__parameters:\n    x: !!python/object:os.system [echo]\n")   # still a safe loader
    with pytest.raises(ConfigError, match="not valid YAML"):
        node_parameters([f], "/quad1/dynamics")
