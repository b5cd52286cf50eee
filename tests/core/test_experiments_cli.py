"""The tsquad validate / step commands write their plots, CSV and metrics."""
import json

import numpy as np
import pytest

from tsquad_bringup.cli import main


def test_step_command_writes_outputs(tmp_path):
    out = tmp_path / "step"
    assert main(["step", "--ops", "uniform", "--target", "1,-1,2", "--yaw-deg", "-30",
                 "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["target_m"] == [1.0, -1.0, 2.0] and np.isclose(m["yaw_deg"], -30.0)
    assert m["settling_time_s"] < 5.0 and m["final_position_error_m"] < 0.01
    assert m["closed_loop_max_real_eig"] < 0
    for name in ("states.png", "path3d.png", "trajectory.csv"):
        assert (out / name).stat().st_size > 1000
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,phi,dphi")
    assert len(rows) == 10001 + 1          # 10 s at 1 kHz, t = 0 included, plus header


@pytest.mark.long_sim
def test_validate_is_repeatable_and_ts_tracks_the_attitude(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["validate", "--ops", "uniform", "--out", str(a)]) == 0
    assert main(["validate", "--ops", "uniform", "--out", str(b)]) == 0
    ma = json.loads((a / "metrics.json").read_text())
    mb = json.loads((b / "metrics.json").read_text())
    assert ma["nrmse"] == mb["nrmse"]            # fixed seed
    assert set(ma["nrmse"]) == {"phi", "dphi", "theta", "dtheta", "psi", "dpsi",
                                "x", "dx", "y", "dy", "z", "dz"}
    # near hover the T-S attitude dynamics equal the nonlinear ones to a few %
    for s in ("phi", "theta", "psi"):
        assert ma["nrmse"][s] < 0.1, s
    assert 0 <= ma["nrmse_max"] <= 1


def test_bad_target_is_rejected(capsys):
    import pytest
    with pytest.raises(SystemExit):
        main(["step", "--target", "1,2", "--out", "/tmp/never"])
    assert "three comma-separated" in capsys.readouterr().err


def test_bad_config_exits_2_naming_file_and_field(tmp_path, capsys):
    from tsquad_msgs_py.params_file import config_dir
    bad = tmp_path / "ops.yaml"
    bad.write_text(
        (config_dir() / "ops" / "uniform.yaml").read_text().replace("sigma_psi:   [0.2,", "sigma_psi:   [-0.2,")
    )
    assert main(["step", "--ops", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"tsquad step: {bad}: ops.sigma_psi:" in err
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_negative_numbers_are_values_as_typed():
    """`tsquad step --target -2,1,3 --yaw-deg -30`: argparse alone reads -2,1,3 as an option."""
    from tsquad_bringup.cli import attach_negative_values, build_parser

    argv = ["step", "--target", "-2,1,3", "--yaw-deg", "-30", "--out", "o"]
    with pytest.raises(SystemExit):
        build_parser().parse_args(argv)  # what users hit before
    a = build_parser().parse_args(attach_negative_values(argv))
    assert tuple(a.target) == (-2.0, 1.0, 3.0) and a.yaw_deg == -30.0
