"""The lock-step clock's first step waits for vehicles that load compiled code before they answer.

A plant and a controller on /clock load their compiled code before the first step (up to 30 s
each: ``WARM_WAIT_S``), seconds on a cold numba cache. The clock waited 5 s for the first answers,
then dropped every vehicle from lock-step, and the first flight of a fresh clone raced
unsynchronised (agreement 0.6 m). Here a vehicle answers t = 0 only after 6 s: the clock must
wait for it (no late step) and fly every later step in lock-step."""
import threading

DELAY_S = 6.0     # > the old 5 s limit, well inside first_step_timeout_s (40 s)
STEPS = 20


def test_first_step_waits_for_a_slow_first_answer(rt_args):
    rt = rt_args()
    from tsquad_bringup.clock_node import ClockNode
    from tsquad_msgs_py import msg as M

    clock = ClockNode(parameter_overrides=[
        rt.Parameter("lockstep_topics", value=["/quad0/cmd_wrench"]),
        rt.Parameter("lockstep_timeout_s", value=0.5),
        rt.Parameter("real_time_factor", value=0.0),
        rt.Parameter("duration_s", value=STEPS * 0.01)])
    vehicle = rt.Node("vehicle", namespace="/quad0")
    pub = vehicle.create_publisher(M.WrenchStamped, "cmd_wrench", 10)
    seen, ready, timers = [], threading.Event(), []

    def answer(t_ns):
        w = M.WrenchStamped()
        w.header.stamp.sec, w.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        pub.publish(w)

    def on_clock(msg):
        t = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if t in seen:
            return                      # the clock re-sends t = 0 while it waits
        seen.append(t)
        if t == 0:                      # "loading compiled code": answer t = 0 later, from a timer thread
            timers.append(threading.Timer(DELAY_S, lambda: (answer(0), ready.set())))
            timers[-1].start()
        elif ready.is_set():
            answer(t)

    vehicle.create_subscription(M.Clock, "/clock", on_clock, 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(clock)
    ex.add_node(vehicle)
    try:
        clock.run(ex)
    finally:
        for t in timers:
            t.cancel()
    assert clock.late_steps == 0
    assert seen == [k * 10_000_000 for k in range(STEPS)]     # the last step is published, not spun
    assert clock.set.dropped == []
