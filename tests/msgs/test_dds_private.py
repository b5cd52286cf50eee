"""The cyclonedds-python private API the standalone runtime uses (standalone/dds_private.py) is all
there in the installed release; when a release drops or renames a name, this fails naming it."""
from __future__ import annotations

from importlib.metadata import version

import pytest

from tsquad_msgs_py.standalone import dds_private

pytestmark = pytest.mark.standalone_only     # the standalone runtime's own dependency


@pytest.fixture(scope="module")
def participant():
    from cyclonedds.domain import DomainParticipant

    from tsquad_msgs_py.standalone.config import domain_id, ensure_cyclonedds_uri
    ensure_cyclonedds_uri()
    p = DomainParticipant(domain_id(None))
    yield p
    dds_private.delete_participant(p)


def test_every_private_name_the_runtime_uses_is_there(participant):
    missing = dds_private.check_surface(participant)
    assert missing == [], (f"cyclonedds-python {version('cyclonedds')} (dds_private.py was written against "
                           f"{dds_private.WRITTEN_AGAINST}) lacks: {', '.join(missing)}")


def test_a_missing_name_is_reported_by_its_name(participant, monkeypatch):
    """The check is not vacuous: a class attribute and a live object's attribute taken away are named."""
    from cyclonedds.core import WaitSet
    from cyclonedds.pub import DataWriter
    monkeypatch.delattr(WaitSet, "_waitset_wait")
    real_init = DataWriter.__init__

    def init_without_representation(self, *a, **kw):
        real_init(self, *a, **kw)
        del self._use_version_2
    monkeypatch.setattr(DataWriter, "__init__", init_without_representation)
    assert dds_private.check_surface(participant) == ["cyclonedds.core.WaitSet._waitset_wait",
                                                      "DataWriter._use_version_2"]


def test_raw_write_and_take_carry_the_serialized_sample(participant):
    """write_raw / take_raw move the bytes DataWriter.write / DataReader.take would (XCDR1 of a
    two-field struct: header, int32, padding to 8, float64)."""
    import struct

    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl import types as t
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from tsquad_msgs_py import qos as Q

    Pair = make_idl_struct("Pair", "tsquad::test::Pair", {"a": t.int32, "b": t.float64})
    qos = Q.to_dds(Q.QoSProfile(depth=10, durability=Q.DurabilityPolicy.TRANSIENT_LOCAL), b"")
    topic = Topic(participant, "tsquad_dds_private_pair", Pair, qos)
    writer, reader = DataWriter(participant, topic, qos=qos), DataReader(participant, topic, qos=qos)
    data = b"\x00\x01\x00\x00" + struct.pack("<i4xd", 7, 2.5)
    assert dds_private.write_raw(writer, data) == 0
    got = dds_private.take_raw(reader, 10)
    assert [bytes(d) for d, info in got if info.valid_data] == [data]
    assert Pair.deserialize(data) == Pair(7, 2.5)
