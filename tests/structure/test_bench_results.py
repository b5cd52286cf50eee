"""Benchmark results are data (bench/results.py): what one run appends, and that every committed
bench/results/*.jsonl entry says where its figures come from."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("bench_results", ROOT / "bench" / "results.py")
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
BENCHES = sorted(p.stem for p in (ROOT / "bench").glob("*.py") if p.stem != "results")


def test_record_appends_one_entry_per_run(tmp_path, monkeypatch):
    monkeypatch.delenv("TSQUAD_BENCH_RECORD", raising=False)
    monkeypatch.setenv("TSQUAD_BENCH_NOTE", "machine shared")
    first = results.record("core", {"vehicle_steps_per_s": {"1000": 3.1e6}}, [str(ROOT / "bench/core.py"), "--ops",
                                                                            "uniform"], directory=tmp_path,
                           machine_figures={"sleep_wake_us": 24.0})
    results.record("core", {"vehicle_steps_per_s": {"1000": 2.9e6}}, ["bench/core.py"], directory=tmp_path,
                   machine_figures={}, note="quiet")
    lines = (tmp_path / "core.jsonl").read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[0]) == first
    assert first["command"] == "python bench/core.py --ops uniform"
    assert first["note"] == "machine shared" and json.loads(lines[1])["note"] == "quiet"
    assert first["date"].endswith("Z") and len(first["date"]) == len("2026-12-25T14:41:43Z")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    assert first["commit"] == head
    m = first["machine"]
    assert m["sleep_wake_us"] == 24.0 and m["cores"] >= 1 and len(m["load_avg"]) == 3
    assert m["python"] == sys.version.split()[0] and m["numpy"]
    assert [e["result"]["vehicle_steps_per_s"]["1000"] for e in results.entries("core", tmp_path)] == [3.1e6, 2.9e6]


def test_a_dirty_tree_is_marked(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "a.txt").write_text("1\n")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "add", "a.txt"], check=True)
    subprocess.run([*git, "commit", "-qm", "a"], check=True)
    assert "dirty" not in results.git_state(tmp_path) and len(results.git_state(tmp_path)["commit"]) == 40
    (tmp_path / "a.txt").write_text("2\n")
    assert results.git_state(tmp_path)["dirty"] is True
    assert results.git_state(tmp_path / "nowhere") == {"commit": None}


def test_recording_can_be_switched_off_and_emit_still_prints(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TSQUAD_BENCH_RECORD", "0")
    assert results.record("core", {"x": 1}, ["bench/core.py"], directory=tmp_path, machine_figures={}) is None
    results.emit("core", {"x": 1}, ["bench/core.py"], directory=tmp_path, machine_figures={})
    assert not (tmp_path / "core.jsonl").exists()
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == {"x": 1}


@pytest.mark.parametrize("bench", BENCHES)
def test_every_bench_appends_its_result(bench):
    """Each bench/*.py hands its last JSON line to results.emit under its own name."""
    text = (ROOT / "bench" / f"{bench}.py").read_text()
    assert f'emit("{bench}"' in text and "print(json.dumps(result" not in text


@pytest.mark.parametrize("path", sorted((ROOT / "bench" / "results").glob("*.jsonl")), ids=lambda p: p.name)
def test_every_committed_entry_names_its_source(path):
    assert path.stem in BENCHES
    entries = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    assert entries
    for e in entries:
        assert {"date", "command", "result"} <= e.keys() and e["command"].startswith("python bench/")
        assert "machine" in e and "commit" in e
        if "source" in e:            # copied from the old prose log
            assert e["source"].startswith("transcribed from the log of 20")
        else:                        # appended by a run: the full record
            assert e["date"].endswith("Z") and e["commit"] and {"cores", "load_avg", "python"} <= e["machine"].keys()
