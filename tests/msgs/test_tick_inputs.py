"""nodekit.TickInputs: inputs read at the node's tick; on the standalone runtime their arrival
does not wake the executor, and ``drain`` delivers everything that arrived, in order."""
from tsquad_msgs_py.nodekit import TickInputs


def test_passive_inputs_wait_for_the_drain_and_lose_nothing(rt):
    from tsquad_msgs_py.msg import String
    node = rt.Node("ticker")
    pub = node.create_publisher(String, "/tick_in", 10)
    got, witness = [], []
    inputs = TickInputs()
    inputs.add(node.create_subscription(String, "/tick_in", lambda m: got.append(m.data), 10))
    node.create_subscription(String, "/tick_in", lambda m: witness.append(m.data), 10)    # event-driven
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    for k in range(3):
        pub.publish(String(data=f"m{k}"))
    for _ in range(200):
        if len(witness) == 3:
            break
        ex.spin_once(0.05)
    assert witness == ["m0", "m1", "m2"]
    standalone = rt.get_runtime_name() == "standalone"
    if standalone:
        assert got == []                    # the executor ran the witness, not the passive one
    n = inputs.drain()
    assert got == ["m0", "m1", "m2"]        # in order, none lost
    assert n == (3 if standalone else 0)    # rclpy: its executor ran them on arrival
    assert inputs.drain() == 0 and got == ["m0", "m1", "m2"]


def test_disabled_inputs_stay_event_driven(rt):
    from tsquad_msgs_py.msg import String
    node = rt.Node("ticker")
    pub = node.create_publisher(String, "/tick_in2", 10)
    got = []
    inputs = TickInputs(enabled=False)
    inputs.add(node.create_subscription(String, "/tick_in2", lambda m: got.append(m.data), 10))
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    pub.publish(String(data="a"))
    for _ in range(200):
        if got:
            break
        ex.spin_once(0.05)
    assert got == ["a"] and inputs.drain() == 0
