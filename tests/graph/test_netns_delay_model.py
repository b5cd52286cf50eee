"""The offline delay model against the graph across hosts (issue 9 item 7; docs/delay.md).

One flight of the x case with 2 followers on netns hosts over 150 ± 20 ms, 10 % loss (the law as
printed, where the delay shows: several cm of radial error), and the fast simulator's model of the
same links (``delay.graph_comm_settings`` at the graph's rates, with the netns input timeout of
config/network.yaml). Tolerance, from what the two do not share: with ideal links the model at the
graph's rates and the graph differ by 0.22 cm radial RMS (docs/delay.md, the agreement floor), and the
draws of delay and loss are different realisations (one seed moves a sweep point by up to 0.1 cm):
|graph − model| ≤ 0.5 cm + 15 % of the model."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tsquad_bringup.net import hosts

WHY = hosts.netns_problem(shaping=True)
pytestmark = [pytest.mark.standalone_only,
              pytest.mark.skipif(WHY is not None, reason=f"netns hosts unavailable: {WHY}"),
              pytest.mark.long_flight]

DELAY_S, JITTER_S, LOSS, DURATION = 0.15, 0.02, 0.10, 20.0


def test_graph_over_delayed_lossy_links_agrees_with_the_offline_delay_model(tmp_path):
    out = tmp_path / "net"
    r = subprocess.run(
        [sys.executable, "-m", "tsquad_bringup.cli", "launch", "--scenario", "x", "--followers", "2",
         "--duration", str(DURATION), "--hosts", "netns", "--runtime", "standalone",
         "--link", f"delay={DELAY_S * 1e3:g}ms,jitter={JITTER_S * 1e3:g}ms,loss={LOSS * 100:g}%",
         "--out", str(out)], capture_output=True, text=True, timeout=300,
        env=dict(os.environ, TSQUAD_RUNTIME="standalone"))
    assert r.returncode == 0, r.stderr[-3000:]
    g = json.loads((out / "metrics.json").read_text())
    age = g["network"]["pose_age_ms"]
    assert 140.0 < age["p50"] < 160.0, age                  # the links did impair: 150 ± 20 ms
    # 10 % of the packets lost: at most 90 % of the poses arrive (measured 0.80; docs/network.md)
    assert 0.7 < g["network"]["delivered_fraction"] <= 0.9 + 0.02

    from tsquad_formation.delay import graph_comm_settings
    from tsquad_formation.delay_sweep import offline_comm_metrics
    from tsquad_formation.scenario import load_scenario, with_overrides
    sc = with_overrides(load_scenario("x"), 2)
    from dataclasses import replace
    sc = replace(sc, duration=DURATION)
    m = offline_comm_metrics(sc, graph_comm_settings(DELAY_S, JITTER_S, LOSS, "none", timeout_s=0.6))
    model, graph = m["radial_error_rms_m"], g["radial_error_rms_m"]
    assert model > 0.01, m                                   # the delay is visible in the model: > 1 cm
    assert abs(graph - model) <= 0.005 + 0.15 * model, (graph, model)
    assert g["min_separation_m"] >= 0.5 * min(sc.radius, sc.spacing)
