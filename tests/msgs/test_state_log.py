"""nodekit.StateLog: a rate-limited state line never leaves a change unlogged.

The controller's "holding hover" / "reference is back" lines go through the node's Warner (one line
per key and second). Before StateLog, a hold that began less than a second after the previous one
was never logged: test_bad_input's reference-loss case saw no "holding hover" for 10 s on CI."""
from tsquad_msgs_py.nodekit import StateLog, Warner


class Log:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(("W", text))

    def info(self, text):
        self.lines.append(("I", text))


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _rig():
    log, clock = Log(), Clock()
    return log, clock, StateLog(Warner(log, 1.0, clock=clock), "hold", "resume")


def _at(clock, log, sl, t, state):
    clock.t = 100.0 + t
    changed = sl.update(state, lambda: "holding", lambda: "back")
    return changed, [text for _, text in log.lines]


def test_a_change_held_back_by_the_rate_limit_is_logged_once_the_limit_allows():
    log, clock, sl = _rig()
    assert _at(clock, log, sl, 0.0, True) == (True, ["holding"])
    assert _at(clock, log, sl, 0.05, False) == (True, ["holding", "back"])
    # a second hold 0.3 s after the first: the limit holds its line back ...
    assert _at(clock, log, sl, 0.3, True) == (True, ["holding", "back"])
    assert _at(clock, log, sl, 0.99, True) == (False, ["holding", "back"])
    # ... and it is logged as soon as a second has passed since the first, the hold still on
    assert _at(clock, log, sl, 1.0, True) == (False, ["holding", "back", "holding"])
    assert _at(clock, log, sl, 1.5, True) == (False, ["holding", "back", "holding"])   # once
    assert log.lines[0][0] == "W" and log.lines[1][0] == "I"


def test_a_flap_that_ends_where_the_log_stands_logs_nothing_more():
    log, clock, sl = _rig()
    _at(clock, log, sl, 0.0, True)
    _at(clock, log, sl, 0.05, False)
    _at(clock, log, sl, 0.3, True)           # held back
    _at(clock, log, sl, 0.4, False)          # back to what the log last said
    for t in (1.2, 2.5, 4.0):
        assert _at(clock, log, sl, t, False) == (False, ["holding", "back"])
    # a later hold is logged at once
    assert _at(clock, log, sl, 5.0, True) == (True, ["holding", "back", "holding"])


def test_no_line_without_a_change():
    log, clock, sl = _rig()
    for t in (0.0, 1.0, 2.0):
        assert _at(clock, log, sl, t, False) == (False, [])
