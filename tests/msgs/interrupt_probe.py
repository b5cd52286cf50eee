"""Child of test_interrupts: SIGTERM whose handler runs inside a take or a spin, deterministically.

A profile hook raises SIGTERM at the first call of a chosen Python function, so Python runs the
handler inside it. Modes:
  ``take``     (default) inside the ``SampleInfo.__init__`` that Cyclone's C ``ddspy_take`` calls per
               sample, in ``Subscription.take`` of the standalone runtime;
  ``spin``     the same in one ``spin_once`` of the runtime's executor, on ``$TSQUAD_RUNTIME`` (rclpy
               or standalone); on rclpy inside the message ``__init__`` that ``take_message`` calls;
  ``callback`` inside the subscription's callback, during ``spin_once``;
  ``task``     (rclpy) inside the ``Task.__init__`` of rclpy's executor, during ``spin_once``;
  ``plain``    as ``take``, with a handler that raises at once (what tsquad had before), to show the
               crash by hand: ``python tests/msgs/interrupt_probe.py plain`` exits -11 with cyclonedds 11.0.1.
Exit 0: KeyboardInterrupt came after the call (printed: the function it came from, then how many
callbacks completed); 3: no interrupt; 4: another exception (printed). A crash, a traceback on
stderr or a node exiting 1 is what ``tsquad_msgs_py.interrupts`` prevents.
"""
import gc
import os
import signal
import sys

MODE = (sys.argv[1:] or ["take"])[0]
SPINS = ("spin", "callback", "task")
if MODE not in SPINS:
    os.environ["TSQUAD_RUNTIME"] = "standalone"
from tsquad_msgs_py import runtime as rt  # noqa: E402
from tsquad_msgs_py.nodekit import install_signal_handlers  # noqa: E402

rt.init(["interrupt_probe"])
from tsquad_msgs_py.msg import String  # noqa: E402

node = rt.Node("interrupt_probe")
completed = []


def on_msg(msg):
    completed.append(msg.data)          # after the handler ran, if it ran in here


sub = node.create_subscription(String, "/interrupt_probe", on_msg, 10)
pub = node.create_publisher(String, "/interrupt_probe", 10)
for i in range(3):
    pub.publish(String(data=f"m{i}"))
if rt.get_runtime_name() == "standalone":        # the samples are in the reader
    from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
    from cyclonedds.util import duration
    ws = WaitSet(sub._reader.participant)
    ws.attach(ReadCondition(sub._reader, SampleState.Any | ViewState.Any | InstanceState.Any))
    ws.wait(duration(seconds=10))
# (rclpy: the spin below waits for them, one spin_once at a time)

if MODE == "plain":
    def plain(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, plain)
else:
    install_signal_handlers()
fired = []


def target(code) -> bool:
    if MODE == "callback":
        return code is on_msg.__code__
    if MODE == "task":
        return code.co_name == "__init__" and code.co_filename.endswith(os.path.join("rclpy", "task.py"))
    return code.co_name == "__init__" and (
        "valid_data" in code.co_varnames or code.co_filename.endswith("_string.py"))


def hook(frame, event, arg):
    code = frame.f_code
    if event == "call" and not fired and target(code):
        fired.append(code.co_name)
        signal.raise_signal(signal.SIGTERM)


ex = None
if MODE in SPINS:
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
sys.setprofile(hook)
try:
    if MODE in SPINS:
        for _ in range(50):                     # until the hook has fired (rclpy: one sample per wait)
            ex.spin_once(timeout_sec=0.2)
            if fired:
                ex.spin_once(timeout_sec=0.0)
                break
    else:
        sub.take()
except KeyboardInterrupt as exc:
    sys.setprofile(None)
    tb = exc.__traceback__
    while tb.tb_next is not None:
        tb = tb.tb_next
    where = tb.tb_frame.f_code.co_name
    del exc, tb
    gc.collect()                                # a half-built object's __del__ would print now
    print("KeyboardInterrupt from", where, fired, len(completed), flush=True)
    sys.exit(0)
except Exception as exc:                        # noqa: BLE001 - what the old handler gave on rclpy
    sys.setprofile(None)
    print("other exception", type(exc).__name__, exc, fired, flush=True)
    sys.exit(4)
sys.setprofile(None)
print("not interrupted", fired, flush=True)
sys.exit(3)
