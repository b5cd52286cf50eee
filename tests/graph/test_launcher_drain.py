"""The launcher's wait for a flight's final samples (``graph.stages.drain``): it waits as long as samples
keep arriving, so a launcher behind a loaded graph records the whole flight (CI's ROS 2 stage,
2026-12-24: a fixed 10 s wait cut the last 0.5-16 s of sim time), and it stops once nothing new has
come for ``timeout`` s, naming what is missing. Time is a fake clock that each spin advances by
50 ms, as the launcher's ``spin_once(timeout_sec=0.05)`` does when nothing is ready."""
import types

import pytest

RATE_HZ, DURATION = 100.0, 2.0
LAST = int(DURATION * RATE_HZ)


class FakeMonitor:
    """One vehicle whose odometry arrives ``per_spin`` ticks at a time from ``start``, up to ``stop``."""

    def __init__(self, start: int, per_spin: int, stop: int):
        self.records, self.rate_hz = None, RATE_HZ
        self.tick, self.per_spin, self.stop = start, per_spin, stop

    def arrive(self):
        self.tick = min(self.stop, self.tick + self.per_spin)

    def drain(self):
        return 0

    def missing_final(self, k):
        return [] if self.tick >= k else ["/quad0/odom"]

    def progress(self):
        return (self.tick,)


def _drain(monitor, timeout=1.0, cap=30.0):
    from tsquad_bringup.graph import stages
    now = [0.0]

    def spin_once(timeout_sec=None):
        now[0] += 0.05
        monitor.arrive()
    plant = types.SimpleNamespace(fqn="/quad0/dynamics", namespace="/quad0", name="dynamics")
    f = types.SimpleNamespace(monitor=monitor, duration=DURATION, specs=[plant], recording_missing=None,
                              children=[types.SimpleNamespace(spec=plant, poll=lambda: None)],
                              executor=types.SimpleNamespace(spin_once=spin_once))
    stages.drain(f, timeout=timeout, cap=cap, clock=lambda: now[0])
    return f, now[0]


def test_a_launcher_far_behind_keeps_taking_until_the_final_tick(capsys):
    # 150 ticks behind at one tick per spin: 7.5 s of waiting, far past the 1 s without news
    f, waited = _drain(FakeMonitor(start=LAST - 150, per_spin=1, stop=LAST))
    assert f.recording_missing == [] and f.monitor.tick == LAST
    assert waited == pytest.approx(150 * 0.05)
    assert "warning" not in capsys.readouterr().err


def test_samples_that_stop_coming_end_the_wait_after_the_timeout_and_are_named(capsys):
    f, waited = _drain(FakeMonitor(start=LAST - 150, per_spin=1, stop=LAST - 100))
    assert f.recording_missing == ["/quad0/odom"]
    # 50 spins of news, then 1 s without any
    assert waited == pytest.approx(50 * 0.05 + 1.0, abs=0.051)
    assert f"the final sample (tick {LAST}) of ['/quad0/odom'] did not arrive" in capsys.readouterr().err


def test_the_wait_has_a_cap_however_slowly_samples_come():
    f, waited = _drain(FakeMonitor(start=0, per_spin=1, stop=LAST), cap=3.0)
    assert f.recording_missing == ["/quad0/odom"] and waited == pytest.approx(3.0, abs=0.051)
