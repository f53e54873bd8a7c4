"""``ringdot fleet record``: subscribe to every vehicle under a prefix and record what arrives.

One JSON line per message (streamed, flushed per line: :class:`ringdot.localization.stream.
LineStream`): ``{received, topic, vehicle, kind, message}`` with ``received`` the Unix time the
recorder got it, ``kind`` ``pose`` or ``status`` and ``message`` the decoded payload (topics and
payloads: :mod:`ringdot.fleet.topics`). Retained status messages arrive at once, so a recording
starts with the last known state of every vehicle. A payload that is not a JSON object is counted
(``malformed``), not recorded.
"""

from __future__ import annotations

import json
import queue
import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ringdot.errors import DeviceError
from ringdot.fleet.topics import BrokerUrl
from ringdot.localization.mqtt_sink import make_client
from ringdot.localization.stream import LineStream


@dataclass
class FleetSummary:
    messages: int = 0
    malformed: int = 0
    poses: Counter = field(default_factory=Counter)
    """Pose messages per vehicle."""
    states: dict[str, str] = field(default_factory=dict)
    """Last status ``state`` per vehicle."""
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        vehicles = sorted(set(self.poses) | set(self.states))
        return {
            "messages": self.messages,
            "malformed": self.malformed,
            "vehicles": {
                v: {"poses": self.poses.get(v, 0), "state": self.states.get(v)} for v in vehicles
            },
            "seconds": self.seconds,
        }


class FleetRecorder:
    """Subscribes to the vehicles under ``url`` and writes each message to ``out``."""

    def __init__(self, url: BrokerUrl, out: LineStream, connect_timeout: float = 5.0) -> None:
        self.url = url
        self.out = out
        self.summary = FleetSummary()
        self._inbox: queue.Queue[tuple[float, str, bytes]] = queue.Queue()
        self._subscribed = threading.Event()
        self._refused: str | None = None
        client = make_client(url, f"ringdot-fleet-{uuid.uuid4().hex[:8]}")
        client.reconnect_delay_set(min_delay=1, max_delay=10)
        client.on_connect = self._on_connect
        client.on_connect_fail = self._on_connect_fail
        client.on_subscribe = self._on_subscribe
        client.on_message = self._on_message
        self._client = client
        try:
            client.connect_async(url.host, url.port, keepalive=10)
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{url}: cannot connect to the MQTT broker ({exc})") from None
        client.loop_start()
        if not self._subscribed.wait(connect_timeout) or self._refused:
            client.loop_stop()
            why = self._refused or f"no answer within {connect_timeout:g} s"
            raise DeviceError(f"{url}: cannot subscribe at the MQTT broker ({why})")

    # paho's network thread: subscribe on every (re)connect, hand messages to the main thread
    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason: Any, props: Any) -> None:
        if reason.is_failure:
            self._refused = str(reason)
            self._subscribed.set()
            return
        client.subscribe([(topic, 1) for topic in self.url.subscriptions()])

    def _on_connect_fail(self, client: Any, userdata: Any) -> None:
        if not self._subscribed.is_set():  # later failures are retried by the network thread
            self._refused = "connection refused or broker unreachable"
            self._subscribed.set()

    def _on_subscribe(self, client: Any, userdata: Any, mid: Any, reasons: Any, props: Any) -> None:
        failed = [r for r in reasons if r.is_failure]
        if failed:
            self._refused = f"subscription refused: {failed[0]}"
        self._subscribed.set()

    def _on_message(self, client: Any, userdata: Any, msg: Any) -> None:
        self._inbox.put((time.time(), msg.topic, bytes(msg.payload)))

    def _record(self, received: float, topic: str, payload: bytes) -> None:
        where = self.url.parse_topic(topic)
        try:
            message = json.loads(payload)
        except (UnicodeDecodeError, json.JSONDecodeError):
            message = None
        if where is None or not isinstance(message, dict):
            self.summary.malformed += 1
            return
        vehicle, kind = where
        self.out.write(
            {
                "received": received,
                "topic": topic,
                "vehicle": vehicle,
                "kind": kind,
                "message": message,
            }
        )
        self.summary.messages += 1
        if kind == "pose":
            self.summary.poses[vehicle] += 1
        elif isinstance(message.get("state"), str):
            self.summary.states[vehicle] = message["state"]

    def run(
        self,
        duration: float | None = None,
        max_messages: int | None = None,
        until: Callable[[FleetSummary], bool] | None = None,
    ) -> FleetSummary:
        """Record until ``duration`` seconds passed, ``max_messages`` were recorded, ``until``
        says so, or Ctrl-C (which ends the recording normally)."""
        start = time.monotonic()
        try:
            while True:
                if max_messages is not None and self.summary.messages >= max_messages:
                    break
                if until is not None and until(self.summary):
                    break
                wait = 0.2
                if duration is not None:
                    left = duration - (time.monotonic() - start)
                    if left <= 0:
                        break
                    wait = min(wait, left)
                try:
                    item = self._inbox.get(timeout=wait)
                except queue.Empty:
                    continue
                self._record(*item)
        except KeyboardInterrupt:
            pass
        finally:
            self._client.disconnect()
            self._client.loop_stop()
        self.summary.seconds = time.monotonic() - start
        return self.summary
