"""Cyclone DDS configuration and domain id for the standalone runtime."""
from __future__ import annotations

import os

from .. import LOOPBACK_CONFIG


def ensure_cyclonedds_uri() -> str:
    """Use the packaged loopback-only configuration unless CYCLONEDDS_URI is set.

    Must run before the first DDS entity of the process is created."""
    uri = os.environ.get("CYCLONEDDS_URI", "").strip()
    if not uri:
        uri = "file://" + LOOPBACK_CONFIG
        os.environ["CYCLONEDDS_URI"] = uri
    return uri


def domain_id(explicit: int | None = None) -> int:
    """``ROS_DOMAIN_ID`` as in ROS 2 (default 0, valid 0..232)."""
    if explicit is None:
        text = os.environ.get("ROS_DOMAIN_ID", "").strip()
        if not text:
            return 0
        try:
            explicit = int(text)
        except ValueError:
            raise ValueError(f"ROS_DOMAIN_ID must be an integer, got {text!r}") from None
    if not 0 <= int(explicit) <= 232:
        raise ValueError(f"ROS_DOMAIN_ID must be in 0..232, got {explicit}")
    return int(explicit)
