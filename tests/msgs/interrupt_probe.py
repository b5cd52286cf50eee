"""Child of test_interrupts: SIGTERM whose handler runs inside a take's C code, deterministically.

A profile hook raises SIGTERM at the first call of the Python that the C take calls per sample:
Cyclone's ``ddspy_take`` builds a ``SampleInfo`` dataclass (standalone runtime), rclpy's
``take_message`` builds the message (its ``__init__``). Python then runs the handler inside that
``__init__``. Modes:
  ``take``  (default) ``Subscription.take`` of the standalone runtime;
  ``spin``  one ``spin_once`` of the runtime's executor, on ``$TSQUAD_RUNTIME`` (rclpy or standalone);
  ``plain`` as ``take``, with a handler that raises at once (what tsquad had before), to show the
            crash by hand: ``python tests/msgs/interrupt_probe.py plain`` exits -11 with cyclonedds 11.0.1.
Exit 0: KeyboardInterrupt came after the take (printed: the function it came from); 3: no interrupt;
4: another exception (printed). A crash (SIGSEGV) is what ``tsquad_msgs_py.interrupts`` prevents.
"""
import os
import signal
import sys

MODE = (sys.argv[1:] or ["take"])[0]
if MODE != "spin":
    os.environ["TSQUAD_RUNTIME"] = "standalone"
from tsquad_msgs_py import runtime as rt  # noqa: E402
from tsquad_msgs_py.nodekit import install_signal_handlers  # noqa: E402

rt.init(["interrupt_probe"])
from tsquad_msgs_py.msg import String  # noqa: E402

node = rt.Node("interrupt_probe")
sub = node.create_subscription(String, "/interrupt_probe", lambda m: None, 10)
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


def hook(frame, event, arg):
    code = frame.f_code
    if event == "call" and not fired and code.co_name == "__init__" and (
            "valid_data" in code.co_varnames or code.co_filename.endswith("_string.py")):
        fired.append(code.co_name)
        signal.raise_signal(signal.SIGTERM)


ex = None
if MODE == "spin":
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
sys.setprofile(hook)
try:
    if MODE == "spin":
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
    print("interrupted after the take in", tb.tb_frame.f_code.co_name, fired, flush=True)
    sys.exit(0)
except Exception as exc:                        # noqa: BLE001 - what the old handler gave on rclpy
    sys.setprofile(None)
    print("other exception", type(exc).__name__, exc, fired, flush=True)
    sys.exit(4)
sys.setprofile(None)
print("not interrupted", fired, flush=True)
sys.exit(3)
