"""Child process for the two-process tests: ``python peer.py MODE [--ros-args ...]``."""
import select
import sys
import time

from tsquad_msgs_py import defs
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.msg import String


def main():
    mode = sys.argv[1]
    rt.init(sys.argv)
    node = rt.Node("peer")
    pubs = []
    if mode == "all_types":
        from samples import runtime_sample, topic_for

        from tsquad_msgs_py.msg import by_type_name
        for name in defs.PUBLIC:
            pubs.append((node.create_publisher(by_type_name(name), topic_for(name), 10), runtime_sample(name)))
    elif mode == "chatter":
        pubs.append((node.create_publisher(String, "chatter", 10), String(data="hello")))
    print("READY " + node.get_fully_qualified_name() + " " + str(pubs[0][0].topic_name), flush=True)

    def tick():
        for p, m in pubs:
            p.publish(m)
    node.create_timer(0.05, tick)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not stdin_closed():
        ex.spin_once(0.2)
    rt.shutdown()


def stdin_closed() -> bool:
    """The test closed our stdin: time to shut down (cleanly, so our endpoints are disposed)."""
    ready, _, _ = select.select([sys.stdin], [], [], 0)
    return bool(ready) and sys.stdin.read(1) == ""


if __name__ == "__main__":
    main()
