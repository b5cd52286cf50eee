"""Child of test_interrupts: SIGTERM whose handler runs inside ``ddspy_take``, deterministically.

A profile hook raises SIGTERM at the first call of ``SampleInfo.__init__``, the Python that
Cyclone's C take calls per sample; Python then runs the handler inside that ``__init__``.
Exit 0: the take returned and KeyboardInterrupt came after it; 3: no interrupt at all.
A crash (SIGSEGV, exit -11) is the bug the handlers of ``tsquad_msgs_py.interrupts`` prevent.
Argument ``plain``: the handler raises at once (what tsquad did before), to show the crash by
hand (``python tests/msgs/interrupt_probe.py plain``: exit -11 with cyclonedds 11.0.1).
"""
import os
import signal
import sys

os.environ["TSQUAD_RUNTIME"] = "standalone"
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from tsquad_msgs_py import runtime as rt  # noqa: E402
from tsquad_msgs_py.nodekit import install_signal_handlers  # noqa: E402

rt.init(["interrupt_probe"])
from tsquad_msgs_py.msg import String  # noqa: E402

node = rt.Node("interrupt_probe")
sub = node.create_subscription(String, "/interrupt_probe", lambda m: None, 10)
pub = node.create_publisher(String, "/interrupt_probe", 10)
for i in range(3):
    pub.publish(String(data=f"m{i}"))
ws = WaitSet(sub._reader.participant)
ws.attach(ReadCondition(sub._reader, SampleState.Any | ViewState.Any | InstanceState.Any))
ws.wait(duration(seconds=10))           # the samples are in the reader

if sys.argv[1:] == ["plain"]:
    def plain(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, plain)
else:
    install_signal_handlers()
fired = []


def hook(frame, event, arg):
    if event == "call" and not fired and "valid_data" in frame.f_code.co_varnames:   # SampleInfo.__init__
        fired.append(frame.f_code.co_name)
        signal.raise_signal(signal.SIGTERM)


sys.setprofile(hook)
try:
    got = sub.take()
except KeyboardInterrupt as exc:
    sys.setprofile(None)
    tb = exc.__traceback__
    while tb.tb_next is not None:
        tb = tb.tb_next
    print("interrupted after the take in", tb.tb_frame.f_code.co_name, fired, flush=True)
    sys.exit(0)
sys.setprofile(None)
print("not interrupted", fired, len(got), flush=True)
sys.exit(3)
