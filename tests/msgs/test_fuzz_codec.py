"""Fuzzing of the generated XCDR1 decoder (issue 12): no byte string makes ``deserialize``
raise anything but ``codec.DecodeError``, and no decoded string or sequence is longer than
the sample it came from.

(a) a deterministic corpus per subscribed type (fuzz_corpus.py): truncation at every
    offset, every single-bit flip, invalid UTF-8 in every string, every length field
    set to 0 / 0xFFFFFFFF / remaining+1, every other encapsulation id, big-endian
    samples, trailing bytes;
(b) Hypothesis (derandomized, so CI is reproducible) on arbitrary bytes and on mutated
    valid samples, plus a seeded numpy mutation loop for volume.
Each type gets >= 100,000 fuzzed samples (MODULE COUNTS is printed at the end with -s).
"""
from __future__ import annotations

import os
import struct
import tracemalloc

import fuzz_corpus as fc
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tsquad_msgs_py.codec import MAX_TRAILING, DecodeError
from tsquad_msgs_py.idl import message_class

pytestmark = pytest.mark.standalone_only   # no runtime under test, or the standalone one pinned

TYPES = fc.SUBSCRIBED
COUNTS: dict = {t: 0 for t in TYPES}
#: per type, on top of the deterministic corpus; .ci/run lowers both for its second and third Python
#: (TSQUAD_FUZZ_MUTATIONS, TSQUAD_FUZZ_EXAMPLES), where the same code is fuzzed again for
#: interpreter differences only
RANDOM_MUTATIONS = int(os.environ.get("TSQUAD_FUZZ_MUTATIONS", "100000"))
HYPOTHESIS = settings(max_examples=int(os.environ.get("TSQUAD_FUZZ_EXAMPLES", "1500")), deadline=None,
                      derandomize=True, database=None,
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    yield
    print("\nfuzzed samples per type: " + ", ".join(f"{t.rsplit('/', 1)[1]}={n}" for t, n in COUNTS.items()))


def outcome(type_name, data):
    """decode -> ('ok', msg) or ('err', DecodeError); anything else propagates (a test failure)."""
    COUNTS[type_name] += 1
    try:
        msg = message_class(type_name).deserialize(data)
    except DecodeError as exc:
        assert exc.type_name == type_name
        assert 0 <= exc.offset <= len(data), exc
        return "err", exc
    return "ok", msg


def check_bounded(type_name, data):
    kind, res = outcome(type_name, data)
    if kind == "ok":
        assert fc.bounded_sizes(res, len(data)) == [], (type_name, data.hex())
    return kind, res


def valid(type_name):
    return [(m, d) for m in fc.valid_samples(type_name) for d in fc.encodings(m)]


# --- (a) deterministic corpus ---------------------------------------------------------------------

@pytest.mark.parametrize("name", TYPES)
def test_valid_both_byte_orders_and_padding(name):
    for m, d in valid(name):
        for pad in range(MAX_TRAILING + 1):           # Cyclone pads the payload to a multiple of 4
            assert outcome(name, d + b"\x00" * pad) == ("ok", m)
        for extra in (4, 5, 8, 64):
            kind, exc = outcome(name, d + b"\x01" * extra)
            assert kind == "err" and "after the end of the message" in exc.reason and exc.offset == len(d)


@pytest.mark.parametrize("name", TYPES)
def test_every_truncation_is_rejected(name):
    for _, d in valid(name):
        for label, cut in fc.truncations(d):
            kind, exc = outcome(name, cut)
            assert kind == "err", label


@pytest.mark.parametrize("name", TYPES)
def test_every_bit_flip_decodes_or_is_rejected(name):
    for _, d in valid(name):
        for label, flipped in fc.bit_flips(d):
            check_bounded(name, flipped)


@pytest.mark.parametrize("name", TYPES)
def test_invalid_utf8_in_every_string_is_rejected_naming_the_field(name):
    cases = 0
    for _, d in valid(name):
        for text, bad in fc.bad_utf8(name, d):
            kind, exc = outcome(name, bad)
            assert kind == "err", (text.path, bad.hex())
            assert "UTF-8" in exc.reason, exc
            leaf = text.path.rsplit(".", 1)[-1].split("[")[0]
            assert leaf in exc.reason, (text.path, exc)
            cases += 1
    has_strings = any(fc.layout(name, d)[1] for _, d in valid(name))
    assert cases > 0 or not has_strings


@pytest.mark.parametrize("name", TYPES)
def test_every_length_field_0_huge_and_one_past_the_end(name):
    seen = 0
    for _, d in valid(name):
        for ln, label, bad, must_fail in fc.bad_lengths(name, d):
            kind, res = check_bounded(name, bad)
            seen += 1
            if must_fail:
                assert kind == "err", (ln, label)
                if label != "0" and ln.path.count("[") == 0:
                    # top-level lengths are diagnosed where they are, naming the field
                    assert res.offset == ln.offset, (ln, label, res)
                    assert ln.path.split("[")[0] in res.reason, (ln, res)
    assert seen > 0 or name == "rosgraph_msgs/msg/Clock"


@pytest.mark.parametrize("name", TYPES)
def test_other_encapsulation_ids_are_rejected(name):
    _, d = valid(name)[1]
    for enc, bad in fc.other_encapsulations(d):
        kind, exc = outcome(name, bad)
        assert kind == "err" and exc.offset == 0 and "encapsulation" in exc.reason, hex(enc)


@pytest.mark.parametrize("name", TYPES)
def test_declared_huge_lengths_allocate_nothing(name):
    """The 2^31 / 0xFFFFFFF0 lengths of the issue: rejected in O(1) memory."""
    for _, d in valid(name):
        for ln, label, bad, _ in fc.bad_lengths(name, d):
            for value in (0xFFFFFFF0, 1 << 31):
                e = ">" if bad[:2] == b"\x00\x00" else "<"
                huge = bad[:ln.offset] + struct.pack(e + "I", value) + bad[ln.offset + 4:]
                tracemalloc.start()
                try:
                    kind, _ = outcome(name, huge)
                    _, peak = tracemalloc.get_traced_memory()
                finally:
                    tracemalloc.stop()
                assert kind == "err"
                assert peak < 64 * len(huge) + 64 * 1024, (ln, peak)


def test_old_crash_sample_from_the_issue():
    """Odometry whose header.frame_id is not UTF-8 (what killed controller_node)."""
    Odometry = message_class("nav_msgs/msg/Odometry")
    m = Odometry()
    m.header.frame_id = "map"
    d = m.serialize()
    bad = d[:16] + b"\xc3\x28p" + d[19:]
    with pytest.raises(DecodeError, match=r"nav_msgs/msg/Odometry.*header\.frame_id.*UTF-8"):
        Odometry.deserialize(bad)


def test_bytes_like_accepted_and_other_objects_rejected():
    Odometry = message_class("nav_msgs/msg/Odometry")
    d = Odometry().serialize()
    assert Odometry.deserialize(bytearray(d)) == Odometry.deserialize(memoryview(d)) == Odometry()
    for bad in (1 << 40, None, "x", [0, 1, 0, 0]):      # bytes(1 << 40) would try to allocate 1 TiB
        with pytest.raises(DecodeError, match="not bytes"):
            Odometry.deserialize(bad)


# --- (b) property-based and volume fuzzing ------------------------------------------------------------

def _bounded_alloc(name, data):
    tracemalloc.start()
    try:
        kind, res = check_bounded(name, data)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # a decoded message holds Python objects (~40x its wire size for float-heavy types);
    # what must never happen is an allocation sized by a declared length
    assert peak < 64 * len(data) + 64 * 1024, (name, len(data), peak)
    return kind


@pytest.mark.parametrize("name", TYPES)
def test_hypothesis_arbitrary_bytes(name):
    @HYPOTHESIS
    @given(st.one_of(st.binary(max_size=512),
                     st.tuples(st.sampled_from([b"\x00\x01\x00\x00", b"\x00\x00\x00\x00"]),
                               st.binary(max_size=1024)).map(lambda t: t[0] + t[1])))
    def run(data):
        check_bounded(name, data)
    run()


@pytest.mark.parametrize("name", TYPES)
def test_hypothesis_mutated_valid_samples(name):
    samples = [d for _, d in valid(name)]

    @HYPOTHESIS
    @given(st.sampled_from(samples), st.lists(st.tuples(st.integers(0, 4095), st.integers(0, 255)), max_size=8),
           st.integers(0, 4096), st.lists(st.tuples(st.integers(0, 4095), st.sampled_from(
               [0, 1, 0x7FFFFFFF, 0x80000000, 0xFFFFFFF0, 0xFFFFFFFF])), max_size=3))
    def run(data, pokes, cut, lengths):
        b = bytearray(data)
        for off, val in pokes:
            b[off % len(b)] = val
        for off, val in lengths:
            off = 4 + (off % max(1, len(b) - 7)) & ~3
            b[off:off + 4] = struct.pack("<I", val)
        b = bytes(b[:max(4, len(b) - cut % 16)] if cut % 3 == 0 else b)
        _bounded_alloc(name, b)
    run()


@pytest.mark.parametrize("name", TYPES)
def test_random_mutations_volume(name):
    """RANDOM_MUTATIONS seeded mutations of valid samples: byte pokes, 32-bit length splices,
    truncations, insertions/deletions, random tails. Every outcome is a message or DecodeError."""
    rng = np.random.default_rng(20260412 + TYPES.index(name))
    samples = [d for _, d in valid(name)]
    specials = [0, 1, 2, 3, 4, 0x7FFFFFFF, 0x80000000, 0xFFFFFFF0, 0xFFFFFFFF]
    decoded = 0
    batch = min(10_000, RANDOM_MUTATIONS)
    for start in range(0, RANDOM_MUTATIONS, batch):
        which = rng.integers(0, len(samples), batch)
        op = rng.integers(0, 5, batch)
        pos = rng.integers(0, 1 << 30, batch)
        val = rng.integers(0, 256, (batch, 4), dtype=np.uint8)
        spec = rng.integers(0, len(specials), batch)
        for i in range(batch):
            d = samples[which[i]]
            p = int(pos[i]) % len(d)
            k = op[i]
            if k == 0:                           # 1..4 random bytes overwritten
                n = 1 + int(pos[i] >> 20) % 4
                m = d[:p] + val[i, :n].tobytes() + d[p + n:]
            elif k == 1:                         # an aligned uint32 replaced by a special length
                q = 4 + ((p - 4) & ~3) if p >= 4 else 4
                m = d[:q] + struct.pack("<I" if d[1] else ">I", specials[spec[i]]) + d[q + 4:]
            elif k == 2:                         # truncated, then a few random bytes appended
                m = d[:p] + val[i, :int(pos[i] >> 25) % 5].tobytes()
            elif k == 3:                         # bytes inserted
                m = d[:p] + val[i, :1 + int(pos[i] >> 22) % 4].tobytes() + d[p:]
            else:                                # bytes deleted
                m = d[:p] + d[p + 1 + int(pos[i] >> 22) % 8:]
            kind, res = outcome(name, m)
            if kind == "ok":
                decoded += 1
                if i % 16 == 0:                  # the size walk is slow; sample it
                    assert fc.bounded_sizes(res, len(m)) == [], m.hex()
    # the mutations must exercise both outcomes, or the test proves little
    assert 0 < decoded < RANDOM_MUTATIONS
