"""The one door to cyclonedds-python's private API: every other module uses only its public one.

Written against cyclonedds-python 11.0.1 (:data:`WRITTEN_AGAINST`; requirements.txt pins it,
the packages' ``standalone`` extra accepts :data:`SUPPORTED`). None of the names below is
promised by cyclonedds: a release, even a patch release, may rename or drop any of them.
:func:`check_surface` lists the ones the installed cyclonedds lacks, and
``tests/msgs/test_dds_private.py`` fails naming each; ``scripts/check_dds_private.py`` (run by
tests/structure) fails when any other module of src/, tests/ or bench/ imports ``cyclonedds._*``
or touches ``__idl__`` or a private attribute of a cyclonedds object.

What each private use buys (what the public API lacks or costs):

* raw samples, ``_clayer.ddspy_take`` / ``ddspy_write`` / ``ddspy_write_ts``: the generated
  XCDR1 codecs (``codec.py``) read and write bytes; ``DataReader.take`` and ``DataWriter.write``
  would go through cyclonedds's generic serializer (~60 µs per Odometry) and two Python wrappers;
* endpoint census, ``_clayer.ddspy_take_endpoint`` with our own sample constructor: the census
  (``census.py``) decodes only the topic name of each endpoint, not its QoS and type identifier;
* entity handles, ``Entity._ref``: the argument of the calls above, and a key that does not keep
  the entity alive (``discovery.entity_gid``);
* a keyed wait set, ``WaitSet._waitset_attach`` / ``_waitset_wait`` / ``_waitset_detach``:
  ``WaitSet.wait`` says how many conditions triggered, not which (the executor's hot path);
* participant deletion, ``Entity._entities`` / ``_get_participant`` / ``_delete``: no public call
  deletes an entity before its Python object is collected (rclpy's shutdown does);
* a writer's data representation, ``DataWriter._use_version_2``: whether the writer sends XCDR1,
  the only encoding the generated serializer writes;
* XTypes bytes, ``__idl__`` and its ``populate`` / ``fill_type_data`` / ``_xt_data`` /
  ``_xt_bytedata``: the on-disk cache of each type's TypeInformation (``xtypes_cache.py``);
  ``idl._xt_builder.XTBuilder`` is where the tests count the types built.
"""
from __future__ import annotations

import gc
import importlib

#: the cyclonedds-python release this module was written and tested against (requirements.txt pins it)
WRITTEN_AGAINST = "11.0.1"
#: the releases the ``standalone`` extra of the packages accepts (setup.py); check_surface() is the judge
SUPPORTED = ">=11.0.1,<11.1"

#: private names of cyclonedds modules and classes: "module:Class.attribute" or "module:attribute"
SURFACE = (
    "cyclonedds._clayer:ddspy_take",
    "cyclonedds._clayer:ddspy_write",
    "cyclonedds._clayer:ddspy_write_ts",
    "cyclonedds._clayer:ddspy_take_endpoint",
    "cyclonedds.core:Entity._entities",
    "cyclonedds.core:Entity._get_participant",
    "cyclonedds.core:Entity._delete",
    "cyclonedds.core:WaitSet._waitset_attach",
    "cyclonedds.core:WaitSet._waitset_detach",
    "cyclonedds.core:WaitSet._waitset_wait",
    "cyclonedds.idl._xt_builder:XTBuilder.process_type",
)
#: private attributes of objects that exist only at run time: (public class, attribute)
INSTANCE_SURFACE = (
    ("DomainParticipant", "_ref"),
    ("DataWriter", "_ref"),
    ("DataWriter", "_use_version_2"),
    ("DataReader", "_ref"),
    ("ReadCondition", "_ref"),
    ("GuardCondition", "_ref"),
    ("WaitSet", "_ref"),
    ("IdlStruct class", "__idl__"),
    ("IdlStruct class", "__idl__.populate"),
    ("IdlStruct class", "__idl__.fill_type_data"),
    ("IdlStruct class", "__idl__._xt_data"),
    ("IdlStruct class", "__idl__._xt_bytedata"),
)

_clayer = None


def _c():
    """``cyclonedds._clayer``, imported on first use (importing this module loads no DDS)."""
    global _clayer
    if _clayer is None:
        _clayer = importlib.import_module("cyclonedds._clayer")
    return _clayer


# --- entities -----------------------------------------------------------------------------------
def entity_handle(entity) -> int:
    """The DDS entity handle (``dds_entity_t``) of a cyclonedds entity (reader, writer, condition...)."""
    return entity._ref


def any_state_mask() -> int:
    """The sample mask of "every sample": any sample, view and instance state."""
    from cyclonedds.core import InstanceState, SampleState, ViewState
    return SampleState.Any | ViewState.Any | InstanceState.Any


def take_raw(reader, n: int, mask: int | None = None):
    """Take up to ``n`` samples of ``reader`` undecoded: ``[(bytes, SampleInfo)]``, or the negative
    DDS return code (an int) on failure. The bytes include the 4-byte encapsulation header."""
    return _c().ddspy_take(reader._ref, any_state_mask() if mask is None else mask, n)


def write_raw(writer, data: bytes, timestamp_ns: int | None = None) -> int:
    """Write serialized ``data`` (encapsulation header included, padded to 4 bytes by the caller)
    as one sample of ``writer``, with this source timestamp (ns since the epoch) if given; the DDS
    return code (0, or negative when Cyclone refuses the sample)."""
    if timestamp_ns is None:
        return _c().ddspy_write(writer._ref, data)
    return _c().ddspy_write_ts(writer._ref, data, int(timestamp_ns))


def take_endpoints(reader, n: int, make_sample, make_qos):
    """Take up to ``n`` samples of a DCPSPublication / DCPSSubscription built-in reader, each built by
    ``make_sample(keybytes, participant_keybytes, handle, topic_name, type_name, qos, info,
    typeid_bytes)`` with ``qos = make_qos(pointer)``; a list, or the negative return code."""
    return _c().ddspy_take_endpoint(reader._ref, n, make_sample, make_qos)


def writes_xcdr1(writer) -> bool:
    """True if ``writer`` sends XCDR version 1 (its QoS names that representation only)."""
    return getattr(writer, "_use_version_2", True) is False


# --- a wait set that says which condition triggered ----------------------------------------------
def waitset_attach(waitset, entity, key: int) -> int:
    """Attach ``entity`` (a condition or entity) to ``waitset`` under ``key``, which
    :func:`waitset_wait` reports when it triggers; the DDS return code."""
    return waitset._waitset_attach(waitset._ref, entity._ref, key)


def waitset_detach(waitset, entity) -> int:
    """Detach ``entity`` from ``waitset``; the DDS return code."""
    return waitset._waitset_detach(waitset._ref, entity._ref)


def waitset_wait(waitset, keys, timeout_ns: int) -> int:
    """Block until an attached condition triggers or ``timeout_ns`` passes; the number triggered
    (0 on timeout, negative on error), their keys written to ``keys`` (a ctypes ``c_void_p`` array)."""
    return waitset._waitset_wait(waitset._ref, keys, len(keys), timeout_ns)


# --- deleting a participant now -----------------------------------------------------------------
def delete_participant(participant) -> None:
    """Delete the DDS participant now, with every entity under it (and Cyclone's threads, when it is
    the last one), as rclpy's shutdown does: the Python objects that still refer to it (topics, the
    graph announcer, a destroyed node kept by its owner) would otherwise keep it, and its sockets
    and timed events, alive until the process exits."""
    if participant is None:
        return
    from cyclonedds.core import Entity
    ref = participant._ref
    for r, e in _entities_snapshot(Entity):       # forget the children: their handles die with it
        if r != ref and e._get_participant(r) == ref:
            Entity._entities.pop(r, None)
    if Entity._entities.pop(ref, None) is not None:
        participant._delete(ref)


def _entities_snapshot(Entity) -> list:
    """cyclonedds-python's registry of live entities (a WeakValueDictionary), copied with the cyclic
    garbage collector held off: a collection during the copy finalises unreachable entities, whose
    ``__del__`` removes them from the registry, and the copy then fails ("dictionary changed size
    during iteration"; seen at shutdown after a test whose nodes were left to the collector)."""
    was = gc.isenabled()
    gc.disable()
    try:
        return list(Entity._entities.items())
    finally:
        if was:
            gc.enable()


# --- XTypes type information --------------------------------------------------------------------
def is_idl_type(msg_type) -> bool:
    """True if ``msg_type`` is a cyclonedds IDL class (it has XTypes type information)."""
    return getattr(msg_type, "__idl__", None) is not None


def xtypes_ready(msg_type) -> bool:
    """True once ``msg_type`` has its XTypes TypeInformation / TypeMapping (built or installed)."""
    return msg_type.__idl__._xt_data[0] is not None


def xtypes_bytes(msg_type) -> tuple[bytes, bytes]:
    """The serialized (TypeInformation, TypeMapping) the C layer reads for ``msg_type``; built by
    cyclonedds's XTBuilder (~10 ms a type) unless they are there already."""
    idl = msg_type.__idl__
    idl.fill_type_data()
    return idl._xt_bytedata


class _Deferred:
    """Stands in for the TypeInformation / TypeMapping objects: builds them on first use."""

    def __init__(self, idl, index: int):
        self._idl, self._index = idl, index

    def __getattr__(self, name):
        idl = self._idl
        idl._xt_data = (None, None)
        idl.fill_type_data()
        return getattr(idl._xt_data[self._index], name)


def install_xtypes_bytes(msg_type, info: bytes, tmap: bytes) -> None:
    """Give ``msg_type`` serialized XTypes bytes (from :func:`xtypes_bytes` of an earlier process):
    what the C layer reads; the Python objects are built only if someone asks for them."""
    idl = msg_type.__idl__
    idl.populate()
    idl._xt_bytedata = (info, tmap)
    idl._xt_data = (_Deferred(idl, 0), _Deferred(idl, 1))


def xtypes_builder_class():
    """cyclonedds's ``XTBuilder`` (its ``process_type`` builds one type's XTypes objects)."""
    return importlib.import_module("cyclonedds.idl._xt_builder").XTBuilder


# --- the surface itself -------------------------------------------------------------------------
def private_attribute_names() -> frozenset:
    """Private attribute names of the cyclonedds classes whose objects tsquad holds (entities, IDL
    types, sample infos), ``__idl__`` included: what ``scripts/check_dds_private.py`` looks for."""
    import inspect
    import re
    modules = [importlib.import_module(m) for m in (
        "cyclonedds.core", "cyclonedds.domain", "cyclonedds.pub", "cyclonedds.sub", "cyclonedds.topic",
        "cyclonedds.builtin", "cyclonedds.internal", "cyclonedds.idl", "cyclonedds.idl._main")]
    out = {"__idl__"}
    for mod in modules:
        for obj in vars(mod).values():
            if inspect.isclass(obj) and obj.__module__.startswith("cyclonedds"):
                out.update(a for a in dir(obj) if a.startswith("_") and not a.endswith("__"))
        src = inspect.getsource(mod)                      # attributes set in __init__: self._x = ...
        out.update(re.findall(r"self\.(_[A-Za-z]\w*)\s*[:=]", src))
    return frozenset(out)


def _has_path(obj, path: str) -> bool:
    """True if ``obj.a.b...`` (``path`` = ``"a.b..."``) resolves."""
    for part in path.split("."):
        if not hasattr(obj, part):
            return False
        obj = getattr(obj, part)
    return True


def _missing_static() -> list[str]:
    out = []
    for item in SURFACE:
        module, _, path = item.partition(":")
        try:
            obj = importlib.import_module(module)
        except ImportError:
            out.append(f"{module} (module)")
            continue
        if not _has_path(obj, path):
            out.append(f"{module}.{path}")
    return out


def _probe_type():
    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl import types as t
    return make_idl_struct("SurfaceProbe", "tsquad::SurfaceProbe", {"value": t.int32})


def _missing_on(label: str, obj) -> list[str]:
    return [f"{cls}.{path}" for cls, path in INSTANCE_SURFACE if cls == label and not _has_path(obj, path)]


def check_surface(participant=None) -> list[str]:
    """The private names this module uses that the installed cyclonedds lacks ([] when all are there).

    Module and class attributes (:data:`SURFACE`) and the IDL class attributes are always checked;
    with a ``participant`` (a ``cyclonedds.domain.DomainParticipant``) also the attributes of live
    entities (:data:`INSTANCE_SURFACE`), on a throwaway topic, writer, reader, read condition,
    guard condition and wait set made on it. Each entry names the attribute, e.g.
    ``"cyclonedds.core.WaitSet._waitset_wait"`` or ``"DataWriter._use_version_2"``."""
    try:
        probe = _probe_type()
    except ImportError as exc:
        return [f"cyclonedds ({exc})"]
    out = _missing_static() + _missing_on("IdlStruct class", probe)
    if participant is None:
        return out
    from cyclonedds.core import GuardCondition, ReadCondition, WaitSet
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    topic = Topic(participant, "tsquad_surface_probe", probe)
    writer, reader = DataWriter(participant, topic), DataReader(participant, topic)
    for label, obj in (("DomainParticipant", participant), ("DataWriter", writer), ("DataReader", reader),
                       ("ReadCondition", ReadCondition(reader, any_state_mask())),
                       ("GuardCondition", GuardCondition(participant)), ("WaitSet", WaitSet(participant))):
        out += _missing_on(label, obj)
    return out
