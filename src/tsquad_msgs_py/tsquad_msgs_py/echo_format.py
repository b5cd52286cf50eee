"""Message -> YAML text as ``ros2 topic echo`` prints it (block style, field order kept)."""
from __future__ import annotations

import dataclasses

import yaml


def to_plain(msg):
    if dataclasses.is_dataclass(msg):
        return {f.name: to_plain(getattr(msg, f.name)) for f in dataclasses.fields(msg)}
    if hasattr(msg, "get_fields_and_field_types"):  # rclpy message
        return {k: to_plain(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)):
        return [to_plain(v) for v in msg]
    if hasattr(msg, "tolist"):
        return msg.tolist()
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    return msg


class _Dumper(yaml.SafeDumper):
    pass


def _dict_representer(dumper, data):
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items())


_Dumper.add_representer(dict, _dict_representer)


def message_to_yaml(msg) -> str:
    return yaml.dump(to_plain(msg), Dumper=_Dumper, default_flow_style=False, sort_keys=False, allow_unicode=True)
