"""/clock subsampled to a node's timers (tsquad_msgs_py.clock_stamps, nodekit.subsample_clock).

The clock node stamps each tick with a staircase of DDS source timestamps; a reader with a
TIME_BASED_FILTER of one step's weight keeps the first tick of every window of that level. The
pure part is checked against the filter rule Cyclone DDS applies (dds_rhc_default.c: a sample is
dropped when its source timestamp minus minimum_separation is before the last kept one); the
node part on the standalone runtime, where a local reader is served inside the write, so after
``publish_at`` returns the sample is stored or was dropped (the node tests run on the standalone
runtime only: on rclpy the time source is rclpy's and nothing is filtered)."""
import time

import pytest

from tsquad_msgs_py.clock_stamps import LEVELS_NS, separation_ns, source_stamp, weights

MS = 1_000_000


def kept(stamps, separation):
    """Indices of the samples a reader with this minimum_separation keeps (Cyclone's rule)."""
    out, last = [], None
    for i, s in enumerate(stamps):
        if last is None or s - separation >= last:
            out.append(i)
            last = s
    return out


@pytest.mark.parametrize("level_ms", [10, 20, 50, 100])
def test_a_level_keeps_the_first_tick_of_each_window(level_ms):
    L = level_ms * MS
    ticks = [k * 10 * MS for k in range(301)]                    # 3 s of a 100 Hz clock
    stamps = [source_stamp(1_700_000_000 * 10**9, t) for t in ticks]
    got = [ticks[i] for i in kept(stamps, weights()[L])]
    want = [t for t in ticks if t % L == 0]
    if level_ms == 20:      # 50 ms is a coarser level 20 does not divide: its odd multiples come too
        want = sorted(set(want) | {t for t in ticks if t % (50 * MS) == 0})
    assert got == want


def test_a_lost_tick_moves_the_kept_one_to_the_next_tick_only():
    ticks = [k * 10 * MS for k in range(40) if k != 4]             # the 40 ms tick is lost
    stamps = [source_stamp(0, t) for t in ticks]
    got = [ticks[i] for i in kept(stamps, weights()[20 * MS])]
    assert got[:5] == [0, 20 * MS, 50 * MS, 60 * MS, 80 * MS]      # 50 in place of 40, then in phase


def test_a_clock_stamped_with_the_wall_time_is_never_filtered():
    t0 = time.time_ns()
    stamps = [t0 + k * 1000 for k in range(1000)]                  # 1 MHz: far faster than any clock
    assert kept(stamps, max(weights().values())) == list(range(1000))


def test_separation_fits_every_timer_or_keeps_every_tick():
    w = weights()
    assert separation_ns([]) == 0
    assert separation_ns([(20 * MS, 20 * MS)]) == w[20 * MS]                     # formation, leader
    assert separation_ns([(100 * MS, 100 * MS), (100 * MS, 200 * MS)]) == w[100 * MS]   # markers
    assert separation_ns([(20 * MS, 20 * MS), (50 * MS, 50 * MS)]) == w[10 * MS]    # common level
    assert separation_ns([(20 * MS, 30 * MS)]) == w[10 * MS]                     # out of phase
    assert separation_ns([(10 * MS, 10 * MS)]) == w[10 * MS]
    assert separation_ns([(2 * MS, 2 * MS)]) == 0                                # finer than any level
    assert sorted(w) == sorted(LEVELS_NS)


@pytest.fixture
def sim_rt():
    from tsquad_msgs_py import runtime as rt
    rt.init(["p", "--ros-args", "-p", "use_sim_time:=true"])
    yield rt
    rt.shutdown()


def _clock_node(rt, name, period_s, subsample, ex):
    """A sim-time node with one timer, in ``ex`` (which makes its /clock reader)."""
    from tsquad_msgs_py.nodekit import subsample_clock
    node = rt.Node(name)
    seen, fired = [], []
    clock = node.get_clock()
    original = clock._set_sim_time
    clock._set_sim_time = lambda ns: (seen.append(ns), original(ns))
    node.create_timer(period_s, lambda: fired.append(clock.now().nanoseconds))
    if subsample:
        subsample_clock(node)
    ex.add_node(node)
    node._clock_sub.callback = clock._set_sim_time
    return node, seen, fired


def _clock_publisher(rt, readers):
    """A /clock publisher on a wall-time node, once ``readers`` readers matched."""
    from tsquad_msgs_py.msg import Clock
    node = rt.Node("clock", cli_args=["--ros-args", "-p", "use_sim_time:=false"], use_global_arguments=False)
    pub = node.create_publisher(Clock, "/clock", 10)
    assert pub.wait_for_subscribers(readers, 10.0)
    return pub


def _one_subsampled_node(rt):
    """A subsampled node with a 20 ms timer, its executor and a /clock publisher it is matched with."""
    ex = rt.SingleThreadedExecutor()
    sub, seen, fired = _clock_node(rt, "formation_like", 0.02, True, ex)
    pub = _clock_publisher(rt, 1)
    return sub, seen, fired, pub, ex


def _publish_ticks(rt, ex, pub, ticks, stamp):
    from tsquad_msgs_py.msg import Clock, Time
    for t in ticks:
        pub.publish_at(Clock(clock=Time(sec=t // 10**9, nanosec=t % 10**9)), stamp(t))
        for _ in range(4):
            ex.spin_once(0.0)


@pytest.mark.standalone_only          # the filter is the standalone runtime's; rclpy keeps its time source
def test_a_subsampled_node_takes_only_its_timer_ticks_and_fires_as_before(sim_rt):
    rt = sim_rt
    ex = rt.SingleThreadedExecutor()
    sub, seen, fired = _clock_node(rt, "formation_like", 0.02, True, ex)
    full, seen_full, fired_full = _clock_node(rt, "unfiltered", 0.02, False, ex)
    pub = _clock_publisher(rt, 2)
    ticks = [k * 10 * MS for k in range(1, 61)]
    anchor = time.time_ns()
    _publish_ticks(rt, ex, pub, ticks, lambda t: source_stamp(anchor, t))
    assert seen_full == ticks                                       # every tick
    assert seen == [ticks[0]] + [t for t in ticks[1:] if t % (20 * MS) == 0 or t % (50 * MS) == 0]
    assert fired == fired_full == [t for t in ticks if t % (20 * MS) == 0]
    # a 30 ms timer from 600 ms: no coarser level than 10 ms fits, the filter is refitted and it fires on time
    late = []
    sub.create_timer(0.03, lambda: late.append(sub.get_clock().now().nanoseconds))
    sub._clock_sub.callback = sub.get_clock()._set_sim_time
    more = [ticks[-1] + k * 10 * MS for k in range(1, 11)]
    assert pub.wait_for_subscribers(2, 10.0)
    _publish_ticks(rt, ex, pub, more, lambda t: source_stamp(anchor, t))
    assert late == [t for t in more if (t - ticks[-1]) % (30 * MS) == 0]
    assert sub.get_clock().now().nanoseconds == more[-1]


@pytest.mark.standalone_only          # the filter is the standalone runtime's; rclpy keeps its time source
def test_a_clock_with_wall_stamps_reaches_a_subsampled_node_in_full(sim_rt):
    rt = sim_rt
    sub, seen, fired, pub, ex = _one_subsampled_node(rt)
    ticks = [k * 10 * MS for k in range(1, 31)]
    _publish_ticks(rt, ex, pub, ticks, lambda t: time.time_ns())    # as rclpy or a simulator stamps
    assert seen == ticks
    assert fired == [t for t in ticks if t % (20 * MS) == 0]


@pytest.mark.standalone_only          # the filter is the standalone runtime's; rclpy keeps its time source
def test_a_reset_timer_refits_the_filter_and_fires_on_its_new_phase(sim_rt):
    rt = sim_rt
    sub, seen, fired, pub, ex = _one_subsampled_node(rt)
    anchor = time.time_ns()
    _publish_ticks(rt, ex, pub, [k * 10 * MS for k in range(1, 6)], lambda t: source_stamp(anchor, t))
    assert sub.get_clock().now().nanoseconds == 50 * MS           # kept: a 50 ms step
    sub.timers[-1].reset()                                         # deadlines now 70, 90 ... ms
    assert pub.wait_for_subscribers(1, 10.0)
    _publish_ticks(rt, ex, pub, [k * 10 * MS for k in range(6, 11)], lambda t: source_stamp(anchor, t))
    assert fired == [20 * MS, 40 * MS, 70 * MS, 90 * MS]
    assert seen[-5:] == [k * 10 * MS for k in range(6, 11)]      # every step: no coarser level fits


@pytest.mark.standalone_only          # the standalone runtime's /clock reader
def test_the_clock_reader_is_made_once_with_its_filter_when_an_executor_takes_the_node(sim_rt):
    """use_sim_time comes before a node's timers and subsample_clock; the reader waits for the
    executor, so it is made once, already filtered, and not replaced (a second reader's discovery
    for every sim-time node at start-up)."""
    from tsquad_msgs_py.clock_stamps import weights
    from tsquad_msgs_py.nodekit import subsample_clock
    rt = sim_rt
    node = rt.Node("made_once")
    made = []
    impl = getattr(node, "_impl", node)
    original = impl._clock_subscription
    impl._clock_subscription = lambda: (made.append(1), original())[1]
    assert node._clock_sub is None and node.get_clock().ros_time_is_active
    node.create_timer(0.02, lambda: None)
    subsample_clock(node)
    assert node._clock_sub is None and not made
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    assert len(made) == 1 and node._clock_sub.minimum_separation_ns == weights()[20 * MS]
    assert [s.topic_name for s in node.subscriptions].count("/clock") == 1
    node.set_parameters([rt.Parameter("use_sim_time", value=False)])   # in the executor: at once
    assert node._clock_sub is None and "/clock" not in [s.topic_name for s in node.subscriptions]
    node.set_parameters([rt.Parameter("use_sim_time", value=True)])
    assert len(made) == 2 and node._clock_sub is not None
