"""Network impairments of ``tsquad launch --hosts netns``: the ``--link`` and ``--partition`` specs.

Pure parsing and the path rule, no ROS, no root (docs/network.md):

* ``--link delay=150ms,jitter=20ms,loss=10%`` sets every vehicle host's link; ``--link
  quad2:loss=30%`` one host's (fields given override the all-host spec; repeatable).
* A packet from host A to host B is impaired once, at B (the receiver), with the worse of
  A's and B's specs field by field (``LinkSpec.worse``): with one spec on every vehicle link
  every path between two hosts gets exactly that one-way delay and loss; ``quad2:loss=30%``
  makes every path to or from quad2 30 % lossy. The ground host's own spec is empty.
* The delay of a packet is ``delay`` + a uniform sample in ``[-jitter, +jitter]`` (so
  "150 ± 20 ms" is literally the range); packets may overtake one another, as with netem.
* ``--partition quad1@25s+3s``: quad1 is cut off (everything it sends or receives dropped)
  from t = 25 s of the flight for 3 s, then healed.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass

GROUND = "ground"


class SpecError(ValueError):
    """A bad ``--link``/``--partition``/``--hosts`` value; the text names the option and field."""


@dataclass(frozen=True)
class LinkSpec:
    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0

    @property
    def impaired(self) -> bool:
        return self.delay_s > 0 or self.jitter_s > 0 or self.loss > 0

    def worse(self, other: "LinkSpec") -> "LinkSpec":
        """The path rule: field-wise the worse of the two ends."""
        return LinkSpec(max(self.delay_s, other.delay_s), max(self.jitter_s, other.jitter_s),
                        max(self.loss, other.loss))

    def as_dict(self) -> dict:
        return {"delay_ms": round(self.delay_s * 1e3, 6), "jitter_ms": round(self.jitter_s * 1e3, 6),
                "loss": self.loss}

    def describe(self) -> str:
        parts = []
        if self.delay_s:
            parts.append(f"delay {self.delay_s * 1e3:g} ms")
        if self.jitter_s:
            parts.append(f"jitter ±{self.jitter_s * 1e3:g} ms")
        if self.loss:
            parts.append(f"loss {self.loss * 100:g} %")
        return ", ".join(parts) or "unimpaired"


@dataclass(frozen=True)
class Partition:
    host: str
    start_s: float
    duration_s: float

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def as_dict(self) -> dict:
        return asdict(self)


_TIME = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(us|ms|s)?\s*$")
_UNIT = {"us": 1e-6, "ms": 1e-3, "s": 1.0}


def parse_time(text: str, option: str, field: str, default_unit: str = "ms") -> float:
    """'150ms', '0.15s', '150' (``default_unit``) -> seconds; SpecError naming option and field."""
    m = _TIME.match(text)
    if not m:
        raise SpecError(f"{option}: field '{field}' needs a time such as 150ms or 0.15s, got {text!r}")
    return float(m.group(1)) * _UNIT[m.group(2) or default_unit]


def parse_fraction(text: str, option: str, field: str) -> float:
    """'10%' or '0.1' -> 0.1, in [0, 1]."""
    t = text.strip()
    try:
        v = float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
    except ValueError:
        raise SpecError(f"{option}: field '{field}' needs a percentage such as 10% (or a fraction 0.1), "
                        f"got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise SpecError(f"{option}: field '{field}' must be between 0% and 100%, got {text!r}")
    return v


def vehicle_hosts(n_vehicles: int) -> list[str]:
    return [f"quad{k}" for k in range(n_vehicles)]


def _check_host(host: str, hosts: list[str], option: str) -> str:
    if host not in hosts:
        raise SpecError(f"{option}: unknown host {host!r} (this fleet's hosts: {', '.join(hosts)})")
    return host


def parse_links(values: list[str] | None, n_vehicles: int) -> dict[str, LinkSpec]:
    """``--link`` values -> {vehicle host: LinkSpec} (every vehicle host present; ground omitted)."""
    hosts = vehicle_hosts(n_vehicles)
    common: dict = {}
    per_host: dict[str, dict] = {}
    for raw in values or []:
        option = f"--link {raw!r}"
        text = raw.strip()
        host = None
        head, sep, rest = text.partition(":")
        if sep and "=" not in head:
            host, text = _check_host(head.strip(), hosts, option), rest
        fields: dict = {}
        for item in filter(None, (s.strip() for s in text.split(","))):
            key, eq, val = item.partition("=")
            key = key.strip()
            if not eq:
                raise SpecError(f"{option}: expected field=value (delay=150ms, jitter=20ms, loss=10%), got {item!r}")
            if key == "delay":
                fields["delay_s"] = parse_time(val, option, key)
            elif key == "jitter":
                fields["jitter_s"] = parse_time(val, option, key)
            elif key == "loss":
                fields["loss"] = parse_fraction(val, option, key)
            else:
                raise SpecError(f"{option}: unknown field {key!r} (fields: delay, jitter, loss)")
        if not fields:
            raise SpecError(f"{option}: no field given (delay=150ms, jitter=20ms, loss=10%)")
        (per_host.setdefault(host, {}) if host else common).update(fields)
    out = {}
    for h in hosts:
        spec = LinkSpec(**{**common, **per_host.get(h, {})})
        if spec.jitter_s > spec.delay_s:
            raise SpecError(f"--link: field 'jitter' ({spec.jitter_s * 1e3:g} ms) must not exceed 'delay' "
                            f"({spec.delay_s * 1e3:g} ms) on host {h}: a packet cannot leave before it was sent")
        out[h] = spec
    return out


_PART = re.compile(r"^\s*([A-Za-z0-9_]+)\s*@\s*([^+]+)\+(.+)$")


def parse_partitions(values: list[str] | None, n_vehicles: int, duration_s: float) -> list[Partition]:
    """``--partition HOST@START+LENGTH`` values (times default to seconds) -> sorted Partitions."""
    hosts = vehicle_hosts(n_vehicles)
    out = []
    for raw in values or []:
        option = f"--partition {raw!r}"
        m = _PART.match(raw)
        if not m:
            raise SpecError(f"{option}: expected HOST@START+LENGTH, e.g. quad1@25s+3s")
        host = _check_host(m.group(1), hosts, option)
        start = parse_time(m.group(2), option, "start", default_unit="s")
        length = parse_time(m.group(3), option, "length", default_unit="s")
        if length <= 0:
            raise SpecError(f"{option}: field 'length' must be > 0")
        if start >= duration_s:
            raise SpecError(f"{option}: field 'start' ({start:g} s) is not within the flight ({duration_s:g} s)")
        out.append(Partition(host, start, length))
    out.sort(key=lambda p: (p.host, p.start_s))
    for a, b in zip(out, out[1:]):
        if a.host == b.host and b.start_s < a.end_s:
            raise SpecError(f"--partition: the partitions of {a.host} at {a.start_s:g} s and {b.start_s:g} s overlap")
    return out


def path_spec(links: dict[str, LinkSpec], sender: str, receiver: str) -> LinkSpec:
    """What a packet from ``sender`` to ``receiver`` gets (the ground's own spec is empty)."""
    return links.get(sender, LinkSpec()).worse(links.get(receiver, LinkSpec()))
