"""Fast XCDR1 (plain CDR) codecs generated from :mod:`defs`.

cyclonedds-python's generic serializer costs ~60 us per Odometry; the codecs
here precompile every run of fixed-size fields (nested fixed structs, fixed
arrays) into one ``struct.Struct`` per possible start alignment, which brings
an Odometry round trip to a few microseconds.  Layout rules (OMG XTypes 1.3,
XCDR version 1, the encoding rmw_cyclonedds_cpp uses): primitives aligned to
their size (max 8) relative to the start of the payload after the 4-byte
encapsulation header; strings and sequences start with a uint32 length
(strings count the terminating NUL); arrays have no length; structs add no
padding of their own.  The tests check byte-equality against cyclonedds-python's
own serializer for every message type.

Decoding is hostile-input safe (issue 12): :func:`decoder` returns ``decode(data)``
which yields a message or raises :class:`DecodeError` (a ``ValueError``) and nothing
else.  Every declared length is checked against the bytes that remain before
anything is sliced or allocated (a sequence of n elements needs at least
n * minimum-element-size bytes), strings must end in NUL and be valid UTF-8,
bounded strings/sequences must respect their bound, only the XCDR1 ids CDR_BE
(0x0000) and CDR_LE (0x0001) are accepted, and at most 3 bytes may follow the
message (the padding to a multiple of 4 that Cyclone DDS and rmw_cyclonedds_cpp
append).  So no decoded string or sequence is longer than the sample, and the
work done is linear in the sample's size.
"""
from __future__ import annotations

import struct
import threading

from . import defs
from .fieldtype import FieldType, parse

_FMT = {
    "bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "int8": ("b", 1), "uint8": ("B", 1),
    "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
    "int64": ("q", 8), "uint64": ("Q", 8), "float32": ("f", 4), "float64": ("d", 8),
}
HEADER_LE = b"\x00\x01\x00\x00"
HEADER_BE = b"\x00\x00\x00\x00"
#: bytes allowed after the last field: padding of the payload to a multiple of 4
MAX_TRAILING = 3
_ENCAPSULATIONS = {0x0000: "CDR_BE", 0x0001: "CDR_LE", 0x0002: "PL_CDR_BE", 0x0003: "PL_CDR_LE",
                   0x0006: "CDR2_BE", 0x0007: "CDR2_LE", 0x0008: "D_CDR2_BE", 0x0009: "D_CDR2_LE",
                   0x000A: "PL_CDR2_BE", 0x000B: "PL_CDR2_LE"}


class DecodeError(ValueError):
    """A sample that is not a well-formed XCDR1 encoding of its type.

    ``type_name`` (ROS name of the sample's type), ``offset`` (byte offset in the
    sample, counting the 4-byte encapsulation header) and ``reason``."""

    def __init__(self, type_name: str, offset: int, reason: str):
        self.type_name, self.offset, self.reason = type_name, offset, reason
        super().__init__(f"malformed {type_name} sample at byte {offset}: {reason}")

    def __reduce__(self):
        return DecodeError, (self.type_name, self.offset, self.reason)


def _fail(type_name, pos, field, reason):
    return DecodeError(type_name, pos, f"field '{field}': {reason}")


def _fail_exc(type_name, pos, end, field, exc):
    if isinstance(exc, UnicodeDecodeError):
        return DecodeError(type_name, pos + exc.start, f"field '{field}': string is not valid UTF-8 "
                                                       f"(byte 0x{exc.object[exc.start]:02x})")
    return DecodeError(type_name, min(pos, end), f"field '{field}': truncated, the sample ends at byte {end}")


def _is_fixed(type_name: str) -> bool:
    for f in defs.MESSAGES[type_name]:
        ft = parse(f[1])
        if ft.is_string or ft.container in ("sequence", "bounded_sequence"):
            return False
        if ft.is_nested and not _is_fixed(ft.base):
            return False
    return True


def _run_structs(items, endian):
    """items: list of (fmt_char, size, count). One Struct per start offset mod 8."""
    out = []
    for start in range(8):
        fmt, off = endian, start
        for ch, size, count in items:
            pad = (-off) % size
            fmt += "x" * pad + f"{count}{ch}" if count != 1 else "x" * pad + ch
            off += pad + size * count
        out.append(struct.Struct(fmt))
    return out


class _Gen:
    def __init__(self, endian: str):
        self.e = endian
        self.paths: list = []
        self.consts: dict[str, object] = {}
        self.n = 0

    def const(self, value, prefix="K"):
        self.n += 1
        name = f"{prefix}{self.n}"
        self.consts[name] = value
        return name

    def var(self, prefix="v"):
        self.n += 1
        return f"{prefix}{self.n}"

    # ---- flattening into ops -------------------------------------------------
    def ser_ops(self, type_name, acc, ops):
        for f in defs.MESSAGES[type_name]:
            ft = parse(f[1])
            a = f"{acc}.{f[0]}"
            if ft.container == "" and ft.is_nested:
                self.ser_ops(ft.base, a, ops)
            elif ft.container == "array" and not ft.is_nested and not ft.is_string:
                ch, size = _FMT[ft.base]
                ops.append(("prim", (ch, size, ft.size), f"*{a}"))
            elif ft.container == "" and not ft.is_string:
                ch, size = _FMT[ft.base]
                ops.append(("prim", (ch, size, 1), a))
            else:
                ops.append(("other", ft, a))

    def emit_ser_ops(self, ops, lines, ind):
        run = []

        def flush():
            if not run:
                return
            structs = self.const(_run_structs([r[1] for r in run], self.e), "S")
            args = ", ".join(r[2] for r in run)
            lines.append(f"{ind}buf += {structs}[(len(buf) - 4) & 7].pack({args})")
            run.clear()

        for op in ops:
            if op[0] == "prim":
                run.append(op)
            else:
                flush()
                self.emit_ser_other(op[1], op[2], lines, ind)
        flush()

    def emit_align(self, lines, ind, size):
        if size > 1:
            lines.append(f"{ind}buf += ZEROS[(-(len(buf) - 4)) & {size - 1}]")

    def emit_ser_scalar(self, ft: FieldType, a, lines, ind):
        """one element (not container) of type ft held in expression a"""
        if ft.is_string:
            s = self.var("s")
            lines.append(f"{ind}{s} = {a}.encode('utf-8')")
            self.emit_align(lines, ind, 4)
            lines.append(f"{ind}buf += {self.const(struct.Struct(self.e + 'I'))}.pack(len({s}) + 1)")
            lines.append(f"{ind}buf += {s}")
            lines.append(f"{ind}buf += b'\\x00'")
        elif ft.is_nested:
            lines.append(f"{ind}ser_{_ident(ft.base)}({a}, buf)")
        else:
            ops = [("prim", (*_FMT[ft.base], 1), a)]
            self.emit_ser_ops(ops, lines, ind)

    def emit_ser_other(self, ft: FieldType, a, lines, ind):
        if ft.container == "":
            self.emit_ser_scalar(ft, a, lines, ind)
            return
        seq = self.var("q")
        lines.append(f"{ind}{seq} = {a}")
        if ft.container != "array":
            self.emit_align(lines, ind, 4)
            lines.append(f"{ind}buf += {self.const(struct.Struct(self.e + 'I'))}.pack(len({seq}))")
            if ft.container == "bounded_sequence":
                lines.append(f"{ind}if len({seq}) > {ft.size}: "
                             f"raise ValueError('sequence longer than bound {ft.size}')")
        else:
            lines.append(f"{ind}if len({seq}) != {ft.size}: "
                         f"raise ValueError('array needs {ft.size} elements, got %d' % len({seq}))")
        if not ft.is_nested and not ft.is_string:
            ch, size = _FMT[ft.base]
            if size > 1:  # Cyclone aligns only when there is an element to write
                lines.append(f"{ind}if {seq}: buf += ZEROS[(-(len(buf) - 4)) & {size - 1}]")
            if ch == "B":
                lines.append(f"{ind}buf += bytes({seq})")
            else:
                lines.append(f"{ind}buf += struct.pack('{self.e}%d{ch}' % len({seq}), *{seq})")
            return
        el = self.var("e")
        lines.append(f"{ind}for {el} in {seq}:")
        self.emit_ser_scalar(FieldType(ft.base, ft.string_capacity), el, lines, ind + "    ")

    # ---- deserialization -----------------------------------------------------
    # Every generated de_X(d, pos, end) sets the marker `w` to the index of the field it
    # is about to read (into the per-function tuple of field paths), checks each declared
    # length against `end - pos` before slicing, and turns struct.error (a fixed run that
    # does not fit) and UnicodeDecodeError into DecodeError naming the field.
    def de_ops(self, type_name, ops, prefix=""):
        """Append ops; return the variable that will hold the object."""
        fields = []
        for f in defs.MESSAGES[type_name]:
            ft = parse(f[1])
            path = prefix + f[0]
            if ft.container == "" and ft.is_nested:
                fields.append((f[0], self.de_ops(ft.base, ops, path + ".")))
                continue
            v = self.var()
            fields.append((f[0], v))
            if ft.container == "array" and not ft.is_nested and not ft.is_string:
                ch, size = _FMT[ft.base]
                ops.append(("prim", (ch, size, ft.size), v, path))
            elif ft.container == "" and not ft.is_string:
                ch, size = _FMT[ft.base]
                ops.append(("prim", (ch, size, 1), v, path))
            else:
                ops.append(("other", ft, v, path))
        obj = self.var("o")
        cls = self.const(None, "C")
        self.consts[cls] = ("class", type_name)
        body = ", ".join(f"'{name}': {v}" for name, v in fields)
        ops.append(("build", f"{obj} = NEW({cls}); {obj}.__dict__.update({{{body}}})"))
        return obj

    def mark(self, lines, ind, path):
        self.paths.append(path)
        lines.append(f"{ind}w = {len(self.paths) - 1}")

    def emit_de_ops(self, ops, lines, ind):
        run, deferred = [], []

        def flush():
            if run:
                structs = self.const(_run_structs([r[1] for r in run], self.e), "S")
                st = self.var("st")
                vals = self.var("t")
                first, last = run[0][3], run[-1][3]
                self.mark(lines, ind, first if first == last else f"{first}..{last}")
                lines.append(f"{ind}{st} = {structs}[(pos - 4) & 7]")
                lines.append(f"{ind}{vals} = {st}.unpack_from(d, pos); pos += {st}.size")
                i = 0
                for r in run:
                    count = r[1][2]
                    if count == 1:
                        lines.append(f"{ind}{r[2]} = {vals}[{i}]")
                    else:
                        lines.append(f"{ind}{r[2]} = list({vals}[{i}:{i + count}])")
                    i += count
                run.clear()
            for b in deferred:
                lines.append(ind + b)
            deferred.clear()

        for op in ops:
            if op[0] == "prim":
                run.append(op)
            elif op[0] == "build":
                if run:
                    deferred.append(op[1])
                else:
                    flush()
                    lines.append(ind + op[1])
            else:
                flush()
                self.emit_de_other(op[1], op[2], op[3], lines, ind)
        flush()

    def emit_de_align(self, lines, ind, size):
        if size > 1:
            lines.append(f"{ind}pos += (-(pos - 4)) & {size - 1}")

    def emit_len(self, lines, ind, n):
        lines.append(f"{ind}{n} = {self.const(struct.Struct(self.e + 'I'))}.unpack_from(d, pos)[0]; pos += 4")

    def emit_de_scalar(self, ft: FieldType, v, path, lines, ind):
        if ft.is_string:
            n = self.var("n")
            self.emit_de_align(lines, ind, 4)
            self.mark(lines, ind, path)
            self.emit_len(lines, ind, n)
            lines.append(f"{ind}if not 0 < {n} <= end - pos: raise FAIL(TN, pos - 4, P[w], 'string length %d "
                         f"(counting the NUL) but %d bytes left' % ({n}, end - pos))")
            if ft.string_capacity:
                lines.append(f"{ind}if {n} > {ft.string_capacity + 1}: raise FAIL(TN, pos - 4, P[w], "
                             f"'string of %d bytes exceeds its bound {ft.string_capacity}' % ({n} - 1))")
            lines.append(f"{ind}if d[pos + {n} - 1]: raise FAIL(TN, pos + {n} - 1, P[w], "
                         f"'string is not NUL-terminated')")
            lines.append(f"{ind}{v} = d[pos:pos + {n} - 1].decode('utf-8'); pos += {n}")
        elif ft.is_nested:
            lines.append(f"{ind}{v}, pos = de_{_ident(ft.base)}(d, pos, end)")
        else:
            self.emit_de_ops([("prim", (*_FMT[ft.base], 1), v, path)], lines, ind)

    def emit_de_other(self, ft: FieldType, v, path, lines, ind):
        if ft.container == "":
            self.emit_de_scalar(ft, v, path, lines, ind)
            return
        n = self.var("n")
        if ft.container == "array":
            lines.append(f"{ind}{n} = {ft.size}")
        else:
            self.emit_de_align(lines, ind, 4)
            self.mark(lines, ind, path)
            self.emit_len(lines, ind, n)
            if ft.container == "bounded_sequence":
                lines.append(f"{ind}if {n} > {ft.size}: raise FAIL(TN, pos - 4, P[w], "
                             f"'sequence of %d elements exceeds its bound {ft.size}' % {n})")
        if not ft.is_nested and not ft.is_string:
            ch, size = _FMT[ft.base]
            if ft.container == "array":
                raise AssertionError("primitive arrays are part of fixed runs")
            lines.append(f"{ind}if {n}:")
            # checked before the alignment (so the offset is the length's); a sequence that
            # fits only without its alignment padding fails in unpack_from (struct.error)
            lines.append(f"{ind}    if {n} * {size} > end - pos: raise FAIL(TN, pos - 4, P[w], "
                         f"'sequence of %d x {size} bytes but %d bytes left' % ({n}, end - pos))")
            if size > 1:
                lines.append(f"{ind}    pos += (-(pos - 4)) & {size - 1}")
            if ch == "B":
                lines.append(f"{ind}    {v} = list(d[pos:pos + {n}]); pos += {n}")
            else:
                lines.append(f"{ind}    {v} = list(struct.unpack_from('{self.e}%d{ch}' % {n}, d, pos)); "
                             f"pos += {n} * {size}")
            lines.append(f"{ind}else:")
            lines.append(f"{ind}    {v} = []")
            return
        elem = FieldType(ft.base, ft.string_capacity)
        if ft.container != "array":
            least = _min_size(elem)
            lines.append(f"{ind}if {n} * {least} > end - pos: raise FAIL(TN, pos - 4, P[w], "
                         f"'sequence of %d elements of at least {least} bytes but %d bytes left' % ({n}, end - pos))")
        lines.append(f"{ind}{v} = []")
        el = self.var("e")
        lines.append(f"{ind}for _ in range({n}):")
        self.emit_de_scalar(elem, el, path, lines, ind + "    ")
        lines.append(f"{ind}    {v}.append({el})")


def _min_size(ft: FieldType) -> int:
    """Fewest bytes one element of `ft` (not a container) can take on the wire (>= 1)."""
    if ft.is_string:
        return 5                      # uint32 length + NUL
    if not ft.is_nested:
        return _FMT[ft.base][1]
    total = 0
    for f in defs.MESSAGES[ft.base]:
        sub = parse(f[1])
        one = _min_size(FieldType(sub.base, sub.string_capacity))
        if sub.container == "array":
            total += sub.size * one
        elif sub.container:
            total += 4
        else:
            total += one
    return max(total, 1)


def _ident(type_name: str) -> str:
    return type_name.replace("/", "__")


def _closure(name: str, seen: dict) -> None:
    """``name`` and every message type nested in it, dependencies first, into ``seen`` (ordered)."""
    if name in seen:
        return
    for f in defs.MESSAGES[name]:
        ft = parse(f[1])
        if ft.is_nested:
            _closure(ft.base, seen)
    seen[name] = None


class _Codecs:
    """The generated ``ser_*``/``de_*`` functions of one byte order, in one namespace that grows
    per message type on first use (a type and the types nested in it): a process compiles the
    few types it sends or takes, not all of ``defs.MESSAGES`` (0.12 s of start-up per process,
    issue 13). Functions call nested ones by name through the shared namespace."""

    def __init__(self, endian: str):
        self.gen = _Gen(endian)
        self.ns: dict = {"struct": struct, "ZEROS": [b"\x00" * i for i in range(8)], "NEW": object.__new__,
                         "FAIL": _fail, "FAIL_EXC": _fail_exc}
        self.done: set = set()
        self.lock = threading.Lock()

    def get(self, prefix: str, type_name: str, resolve_class):
        fn = self.ns.get(prefix + _ident(type_name))
        if fn is None:
            with self.lock:
                self._add(type_name, resolve_class)
            fn = self.ns[prefix + _ident(type_name)]
        return fn

    def _add(self, type_name: str, resolve_class) -> None:
        order: dict = {}
        _closure(type_name, order)
        gen, src = self.gen, []
        for name in order:
            if name in self.done:
                continue
            ops: list = []
            gen.ser_ops(name, "m", ops)
            lines = [f"def ser_{_ident(name)}(m, buf):"]
            gen.emit_ser_ops(ops, lines, "    ")
            lines.append("    return buf")
            src += lines
            ops = []
            obj = gen.de_ops(name, ops)
            gen.paths = []
            body: list = []
            gen.emit_de_ops(ops, body, "        ")
            paths = gen.const(tuple(gen.paths), "P")
            tn = gen.const(name, "TN")
            lines = [f"def de_{_ident(name)}(d, pos, end, P={paths}, TN={tn}):",
                     "    w = 0", "    try:"] + (body or ["        pass"]) + [
                     "    except (struct.error, UnicodeDecodeError) as exc:",
                     "        raise FAIL_EXC(TN, pos, end, P[w], exc) from None",
                     f"    return {obj}, pos"]
            src += lines
        for k, v in gen.consts.items():
            if k not in self.ns:
                self.ns[k] = resolve_class(v[1]) if isinstance(v, tuple) and v and v[0] == "class" else v
        if src:
            exec(compile("\n".join(src), f"<tsquad_msgs_py.codec{gen.e}>", "exec"), self.ns)
        self.done.update(order)


_CODECS = {"<": _Codecs("<"), ">": _Codecs(">")}


def serializer(type_name, resolve_class):
    return _CODECS["<"].get("ser_", type_name, resolve_class)


def deserializers(type_name, resolve_class):
    """(little-endian, big-endian) body decoders ``de(data, pos, end) -> (message, pos)`` of one
    message at byte ``pos`` of ``data`` (no encapsulation header: for payloads inside another
    frame, e.g. a service request after its request-id header). Raise :class:`DecodeError` only."""
    return (_CODECS["<"].get("de_", type_name, resolve_class),
            _CODECS[">"].get("de_", type_name, resolve_class))


def decoder(type_name, resolve_class):
    """``decode(data) -> message`` for a whole sample (encapsulation header included).

    Raises :class:`DecodeError` for anything that is not a well-formed XCDR1 sample of
    ``type_name``, and no other exception."""
    de_le = _CODECS["<"].get("de_", type_name, resolve_class)
    de_be = []          # big-endian samples are rare: compiled on the first one

    def de_be_first(data, pos, end):
        if not de_be:
            de_be.append(_CODECS[">"].get("de_", type_name, resolve_class))
        return de_be[0](data, pos, end)

    def decode(data, _bytes=bytes, _len=len):
        if type(data) is not _bytes:
            if not isinstance(data, (bytearray, memoryview)):   # bytes(n) would allocate n bytes
                raise DecodeError(type_name, 0, f"sample is {type(data).__name__}, not bytes")
            data = _bytes(data)
        end = _len(data)
        if end < 4:
            raise DecodeError(type_name, 0, f"{end} bytes, shorter than the 4-byte encapsulation header")
        kind = data[1]
        if data[0] or kind > 1:
            _unsupported(data, type_name)
        try:
            msg, pos = (de_le if kind else de_be_first)(data, 4, end)
        except DecodeError as exc:
            if exc.type_name == type_name:
                raise
            raise DecodeError(type_name, exc.offset, f"in {exc.type_name}: {exc.reason}") from None
        if end - pos > MAX_TRAILING:
            raise DecodeError(type_name, pos, f"{end - pos} bytes after the end of the message "
                              f"(at most {MAX_TRAILING} padding bytes allowed)")
        return msg

    decode.__name__ = decode.__qualname__ = "decode_" + _ident(type_name)
    return decode


_STAMP = {0: struct.Struct(">iI"), 1: struct.Struct("<iI")}
_U32 = {0: struct.Struct(">I"), 1: struct.Struct("<I")}


def _unsupported(data, type_name: str):
    """Raise the DecodeError of a sample whose encapsulation is not XCDR1 CDR_LE/CDR_BE."""
    enc = (data[0] << 8) | data[1]
    raise DecodeError(type_name, 0, f"unsupported encapsulation 0x{enc:04x} "
                      f"({_ENCAPSULATIONS.get(enc, 'unknown')}); only XCDR1 CDR_LE/CDR_BE is accepted")


def _time_start(data, type_name: str, need: int, what: str):
    """(bytes, endian kind 0/1, time ns) of a sample whose first field is a
    ``builtin_interfaces/Time``, at least ``need`` bytes long (``what`` names that minimum in the
    error); its encapsulation checked."""
    if type(data) is not bytes:
        if not isinstance(data, (bytearray, memoryview)):
            raise DecodeError(type_name, 0, f"sample is {type(data).__name__}, not bytes")
        data = bytes(data)
    if len(data) < need:
        raise DecodeError(type_name, 0, f"{len(data)} bytes, too short for {what} ({need})")
    kind = data[1]
    if data[0] or kind > 1:
        _unsupported(data, type_name)
    sec, nanosec = _STAMP[kind].unpack_from(data, 4)
    return data, kind, sec * 1_000_000_000 + nanosec


def _header_start(data, type_name: str):
    """(bytes, endian kind 0/1, stamp ns) of a sample that begins with a std_msgs/Header, its
    encapsulation and stamp checked (the frame_id is read by :func:`_string` at byte 12)."""
    return _time_start(data, type_name, 16, "a header")


def clock_ns(data) -> int:
    """The time (ns) of a serialized ``rosgraph_msgs/Clock``, without building the message: what
    every sim-time node takes from /clock at the control rate (one ``unpack_from`` instead of two
    objects). Accepts and refuses what :func:`decoder` does (the XCDR1 encapsulation, 8 bytes of
    ``builtin_interfaces/Time``, at most ``MAX_TRAILING`` bytes after them); raises :class:`DecodeError`."""
    data, _kind, t = _time_start(data, "rosgraph_msgs/msg/Clock", 12, "a Clock")
    if len(data) - 12 > MAX_TRAILING:
        raise DecodeError("rosgraph_msgs/msg/Clock", 12, f"{len(data) - 12} bytes after the end of the "
                          f"message (at most {MAX_TRAILING} padding bytes allowed)")
    return t


def clock_msg_ns(msg) -> int:
    """The time of a decoded ``rosgraph_msgs/Clock``, ns: what :func:`clock_ns` reads from its bytes
    (``nodekit.create_read_subscription``'s ``from_msg`` on rclpy)."""
    return msg.clock.sec * 1_000_000_000 + msg.clock.nanosec


def _length(data, pos: int, kind: int, type_name: str, what: str):
    """(the uint32 length of a string or sequence at ``pos``, aligned to 4; the position after it)."""
    pos += -(pos - 4) % 4
    if pos + 4 > len(data):
        raise DecodeError(type_name, pos, f"{what}: no room for its length")
    return _U32[kind].unpack_from(data, pos)[0], pos + 4


def _string(data, pos: int, kind: int, type_name: str, what: str):
    """(the string at ``pos``, the position after it): length aligned to 4, NUL, UTF-8 checked."""
    end = len(data)
    n, pos = _length(data, pos, kind, type_name, what)
    if n < 1 or pos + n > end:
        raise DecodeError(type_name, pos - 4, f"{what} length {n} does not fit the {end}-byte sample")
    if data[pos + n - 1]:
        raise DecodeError(type_name, pos + n - 1, f"{what} does not end in NUL")
    try:
        return data[pos:pos + n - 1].decode("utf-8"), pos + n
    except UnicodeDecodeError as exc:
        raise DecodeError(type_name, pos, f"{what} is not UTF-8: {exc.reason}") from None


def header_stamp_ns(data, type_name: str = "std_msgs/msg/Header") -> int:
    """The stamp (ns) of a serialized sample whose type begins with a ``std_msgs/Header`` (every
    ``*Stamped`` type, Odometry, JointTrajectory …), read without decoding the rest.

    Checks what it reads, as :func:`decoder` does: the XCDR1 encapsulation, the stamp, and the
    ``frame_id`` string (length within the sample, NUL-terminated, UTF-8) — so a sample this accepts
    has a well-formed header; the fields after it are not looked at. Raises :class:`DecodeError`."""
    data, kind, stamp = _header_start(data, type_name)
    _string(data, 12, kind, type_name, "header.frame_id")
    return stamp


def _stamped_plan(type_name: str) -> list:
    """What follows the header of ``type_name``, in wire order: ``(attribute path, kind, struct
    codes)`` with kind ``"s"`` a string (no codes), ``"v"`` a primitive (one code), ``"a"`` a fixed
    array of n primitives (n codes); nested structs are walked. ValueError for a type without a leading
    std_msgs/Header or
    with a sequence or an array of structs after it (not a fixed layout)."""
    fields = defs.MESSAGES[type_name]
    if not fields or fields[0][1] != defs.HEADER:
        raise ValueError(f"{type_name} does not begin with a std_msgs/Header")
    plan: list = []

    def walk(path, ftype):
        ft = parse(ftype)
        if ft.is_string and ft.container == "":
            plan.append((path, "s", ""))
        elif ft.base in _FMT and ft.container == "":
            plan.append((path, "v", _FMT[ft.base][0]))
        elif ft.base in _FMT and ft.container == "array":
            plan.append((path, "a", _FMT[ft.base][0] * ft.size))
        elif ft.base in defs.MESSAGES and ft.container == "":
            for entry in defs.MESSAGES[ft.base]:
                walk(path + (entry[0],), entry[1])
        else:
            raise ValueError(f"not a fixed-size field: {ftype}")
    for entry in fields[1:]:
        walk((entry[0],), entry[1])
    return plan


def _stamped_runs(type_name: str) -> tuple[list, int]:
    """What follows the header of ``type_name`` as runs: ``"s"`` (a string) or the struct codes of
    a run of fixed values, and the one size (the alignment) of those values. ValueError where
    the fixed fields have mixed sizes (padding between them) or the type is no fixed layout."""
    runs: list = []
    for _path, kind, codes in _stamped_plan(type_name):
        if kind == "s":
            runs.append("s")
        elif runs and runs[-1] != "s":
            runs[-1] += codes
        else:
            runs.append(codes)
    sizes = {struct.calcsize(c) for run in runs if run != "s" for c in run}
    if len(sizes) > 1:
        raise ValueError(f"{type_name}: fields of mixed sizes {sorted(sizes)} (padding between them)")
    return runs, (sizes.pop() if sizes else 1)


def stamped_reader(type_name: str):
    """``read(data) -> (stamp_ns, frame_id, values, strings)`` for a type made of a
    ``std_msgs/Header``, then strings and fixed-size fields whose primitives all have one size
    (PoseStamped: 7 float64; Odometry: child_frame_id and 85 float64 …): the header, every fixed
    value flattened in wire order (a tuple), and the other strings (a tuple), without building the
    message — a few µs where the generic decode of an Odometry builds ~12 objects.

    It checks what :func:`decoder` would: the encapsulation, each string (length, NUL, UTF-8),
    that the values fit and that at most 3 padding bytes follow. Raises :class:`DecodeError`."""
    runs, align = _stamped_runs(type_name)
    steps = {k: [None if run == "s" else struct.Struct(e + run) for run in runs]
             for k, e in ((0, ">"), (1, "<"))}

    def read(data):
        data, kind, stamp = _header_start(data, type_name)
        frame, pos = _string(data, 12, kind, type_name, "header.frame_id")
        end = len(data)
        values: tuple = ()
        strings: list = []
        for st in steps[kind]:
            if st is None:
                text, pos = _string(data, pos, kind, type_name, "a string field")
                strings.append(text)
                continue
            pos += -(pos - 4) % align
            if pos + st.size > end:
                raise DecodeError(type_name, pos, f"{end - pos} bytes left for {st.size} bytes of values")
            values += st.unpack_from(data, pos)
            pos += st.size
        if end - pos > MAX_TRAILING:
            raise DecodeError(type_name, pos, f"{end - pos} bytes after the end of the message "
                              f"(at most {MAX_TRAILING} padding bytes allowed)")
        return stamp, frame, values, tuple(strings)

    read.__name__ = read.__qualname__ = "read_" + _ident(type_name)
    return read


def stamped_values(type_name: str):
    """``values(msg) -> (stamp_ns, frame_id, values, strings)``: what :func:`stamped_reader` reads
    from a sample, taken from a message object instead (any runtime's class: the fields are read
    by name) — for the runtimes that hand over messages (``nodekit.create_read_subscription``)."""
    plan = [(path, kind) for path, kind, _codes in _stamped_plan(type_name)]

    def values(msg):
        vals: list = []
        strings: list = []
        for path, kind in plan:
            v = msg
            for name in path:
                v = getattr(v, name)
            if kind == "v":
                vals.append(v)
            elif kind == "a":
                vals.extend(v.tolist() if hasattr(v, "tolist") else v)
            else:
                strings.append(v)
        h = msg.header
        return (int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec), h.frame_id, tuple(vals), tuple(strings))

    return values
