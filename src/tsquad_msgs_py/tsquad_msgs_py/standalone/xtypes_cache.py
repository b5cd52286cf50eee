"""XTypes type information of each message type, cached on disk across processes.

Every DDS topic carries its type's XTypes TypeInformation and TypeMapping. cyclonedds-python
builds them in Python (``XTBuilder``) for each type in each process: ~0.15 s of a vehicle
process's start-up (issue 13). They depend only on the type's definition, our mapping of it to
an IDL class and the cyclonedds version, so the serialized bytes, which are all the C layer
reads (``dds_private.xtypes_bytes``), are kept per (cyclonedds version, the mapping's source, type
and nested definitions) in ``$TSQUAD_CACHE_DIR/xtypes`` (default ``~/.cache/tsquad/xtypes``;
``TSQUAD_CACHE_DIR=off`` disables it). The Python objects
are built only if someone asks for them (``get_type_info()``).

A cache file that is unreadable or malformed is ignored and rewritten.
"""

from __future__ import annotations

import functools
import hashlib
import os
import struct
from pathlib import Path

from .. import defs
from . import dds_private

MAGIC = b"TSQXT1"


def cache_dir() -> Path | None:
    env = os.environ.get("TSQUAD_CACHE_DIR", "").strip()
    if env.lower() == "off":
        return None
    base = Path(env) if env else Path.home() / ".cache" / "tsquad"
    return base / "xtypes"


@functools.lru_cache(maxsize=1)
def _builder_version() -> str:
    """cyclonedds's version and the source of the code that maps our definitions to IDL classes:
    a change to either makes new keys, so a stale entry is never read."""
    from importlib.metadata import version

    here = Path(__file__).resolve().parent.parent
    src = b"".join((here / f).read_bytes() for f in ("idl.py", "fieldtype.py", "standalone/service.py"))
    return version("cyclonedds") + ":" + hashlib.sha256(src).hexdigest()[:16]


def _key(ros_type: str, variant: str = "") -> str:
    cdds_version = _builder_version()
    from ..codec import _closure

    order: dict = {}
    _closure(ros_type, order)
    types = [(n, defs.dds_type_name(n), defs.MESSAGES[n]) for n in order]
    text = repr((cdds_version, variant, types) if variant else (cdds_version, types))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def prime(msg_type) -> None:
    """Give ``msg_type`` its XTypes bytes from the cache, or build them and store them. A service's
    request or reply wrapper (``service.wire_class``: every node's six parameter services have
    twelve) is cached as its payload type's ``wire`` variant."""
    ros_type, variant = getattr(msg_type, "_ros_type_name", None), ""
    if ros_type is None:
        ros_type, variant = getattr(msg_type, "_xtypes_wire_of", None), "wire"
    if ros_type is None or not dds_private.is_idl_type(msg_type) or dds_private.xtypes_ready(msg_type):
        return
    d = cache_dir()
    path = d / f"{_key(ros_type, variant)}.bin" if d is not None else None
    if path is not None:
        try:
            data = path.read_bytes()
            if data.startswith(MAGIC):
                n_info, n_map = struct.unpack_from("<II", data, len(MAGIC))
                start = len(MAGIC) + 8
                info, tmap = data[start : start + n_info], data[start + n_info : start + n_info + n_map]
                if len(info) == n_info and len(tmap) == n_map and start + n_info + n_map == len(data):
                    dds_private.install_xtypes_bytes(msg_type, info, tmap)
                    return
        except OSError:
            pass
    info, tmap = dds_private.xtypes_bytes(msg_type)
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(MAGIC + struct.pack("<II", len(info), len(tmap)) + info + tmap)
        os.replace(tmp, path)  # atomic: concurrent processes never read half a file
    except OSError:
        pass
