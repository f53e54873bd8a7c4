"""The MQTT contract of ringdot (documented in docs/formats.md, "MQTT messages").

Broker URL: ``mqtt://[USER[:PASSWORD]@]HOST[:PORT]/PREFIX`` (port 1883 by default). Under the
topic ``PREFIX`` every vehicle has two topics:

* ``PREFIX/VEHICLE/pose`` — one message per frame: the poses JSONL record of the frame (frame, t,
  x, y, z, heading, method, inliers, outliers, residual_rms, solution, tilt, covariance, reason)
  plus ``schema`` (:data:`POSE_SCHEMA`), ``vehicle`` and ``time`` (Unix time of sending, s);
  QoS 1, not retained;
* ``PREFIX/VEHICLE/status`` — retained, QoS 1: ``{schema, vehicle, state, time, frames, poses,
  dropped_messages}``; ``state`` is ``running`` (sent at connect and then once a second),
  ``finished`` or ``failed`` at the end of a run, and ``offline`` (the broker sends this last will
  when the vehicle vanishes without saying goodbye).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from typing import Any
from urllib.parse import unquote, urlsplit

from ringdot.errors import ConfigError

POSE_SCHEMA = "ringdot.pose/1"
STATUS_SCHEMA = "ringdot.status/1"
DEFAULT_PORT = 1883
STATES = ("running", "finished", "failed", "offline")

_NAME = re.compile(r"^[A-Za-z0-9._-]{1,64}$")


@dataclass(frozen=True)
class BrokerUrl:
    """A parsed ``--mqtt`` value."""

    host: str
    port: int
    prefix: str
    username: str | None = None
    password: str | None = None

    def __str__(self) -> str:  # no password in messages
        return f"mqtt://{self.host}:{self.port}/{self.prefix}"

    def pose_topic(self, vehicle: str) -> str:
        return f"{self.prefix}/{vehicle}/pose"

    def status_topic(self, vehicle: str) -> str:
        return f"{self.prefix}/{vehicle}/status"

    def subscriptions(self) -> list[str]:
        """Every vehicle's pose and status topics."""
        return [self.pose_topic("+"), self.status_topic("+")]

    def parse_topic(self, topic: str) -> tuple[str, str] | None:
        """(vehicle, "pose" | "status") of a topic under this prefix, else None."""
        head = self.prefix + "/"
        if not topic.startswith(head):
            return None
        parts = topic[len(head) :].split("/")
        if len(parts) != 2 or parts[1] not in ("pose", "status"):
            return None
        return parts[0], parts[1]


def parse_broker_url(text: str, option: str = "--mqtt") -> BrokerUrl:
    """``mqtt://HOST:PORT/PREFIX`` -> :class:`BrokerUrl`; :class:`ConfigError` naming ``option``."""

    def fail(why: str) -> ConfigError:
        return ConfigError(f"{option} {text}: {why}")

    try:
        url = urlsplit(text)
        port = url.port
    except ValueError as exc:
        raise fail(f"expected mqtt://HOST:PORT/TOPIC ({exc})") from None
    if url.scheme != "mqtt":
        raise fail("expected mqtt://HOST:PORT/TOPIC (only plain mqtt:// is supported)")
    if not url.hostname:
        raise fail("expected a broker host: mqtt://HOST:PORT/TOPIC")
    prefix = url.path.strip("/")
    if not prefix:
        raise fail("expected a topic after the host: mqtt://HOST:PORT/TOPIC")
    if "#" in text or "+" in prefix or "//" in prefix:
        raise fail("expected a topic without wildcards (+, #) or empty levels")
    if url.query:
        raise fail("expected no ?query")
    return BrokerUrl(
        host=url.hostname,
        port=port or DEFAULT_PORT,
        prefix=prefix,
        username=unquote(url.username) if url.username else None,
        password=unquote(url.password) if url.password else None,
    )


def check_vehicle(name: str, option: str = "--vehicle") -> str:
    """A vehicle name is one topic level: letters, digits, ``.``, ``_``, ``-`` (at most 64)."""
    if not _NAME.match(name):
        raise ConfigError(
            f"{option} {name!r}: expected 1-64 letters, digits, '.', '_' or '-' (one topic level)"
        )
    return name


def default_vehicle() -> str:
    """The host name, made a valid vehicle name."""
    import socket

    name = re.sub(r"[^A-Za-z0-9._-]", "-", socket.gethostname())[:64]
    return name or "vehicle"


def pose_message(vehicle: str, record: dict[str, Any]) -> dict[str, Any]:
    """The ``pose`` message of one frame (``record``: a poses JSONL record)."""
    return {"schema": POSE_SCHEMA, "vehicle": vehicle, "time": time.time(), **record}


def status_message(
    vehicle: str, state: str, frames: int = 0, poses: int = 0, dropped: int = 0
) -> dict[str, Any]:
    assert state in STATES
    return {
        "schema": STATUS_SCHEMA,
        "vehicle": vehicle,
        "state": state,
        "time": time.time(),
        "frames": frames,
        "poses": poses,
        "dropped_messages": dropped,
    }
