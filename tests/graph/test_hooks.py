"""The graph run reaches the hosts and the fault supervisor only through the hook objects it is
handed (``graph.hooks``): the objects the launcher hands over have all it asks for."""
import types

import pytest


def _net_session(tmp):
    from tsquad_bringup.net.hosts import NetConfig, NetSession
    return NetSession(NetConfig(), types.SimpleNamespace(out_dir=tmp))


def _supervisor(tmp):
    from tsquad_bringup.faults.supervisor import Supervisor
    return Supervisor(types.SimpleNamespace(specs=[], monitor=None), [])


@pytest.mark.parametrize("proto_name, make", [("Hosts", _net_session), ("Supervision", _supervisor)])
def test_the_hook_objects_have_what_the_graph_run_asks(tmp_path, proto_name, make):
    from tsquad_bringup.graph import hooks
    proto = getattr(hooks, proto_name)
    fields = set(getattr(proto, "__annotations__", {}))
    methods = {n for n in vars(proto) if not n.startswith("_")} - fields
    obj = make(tmp_path)
    missing = sorted(n for n in fields | methods if not hasattr(obj, n))
    assert methods and not missing, f"{type(obj).__name__} lacks {missing} of graph.hooks.{proto_name}"
    assert all(callable(getattr(obj, n)) for n in methods)
