"""``ringdot run --mqtt mqtt://HOST:PORT/PREFIX --vehicle NAME``: every pose published to a broker
as it is computed (topics and messages: :mod:`ringdot.fleet.topics`).

Connection: the sink connects when it is made and fails within ``connect_timeout`` with one line
when no broker answers (a typo should not pass silently). Afterwards a lost connection is
re-established by paho's network thread (back-off 0.5 s .. ``max_backoff``), while the poses wait
in paho's outgoing queue (QoS 1). The queue is bounded (``queue``); when it is full, newer poses
are dropped and counted in the status message (``dropped_messages``) rather than growing memory
on a vehicle that lost the network for an hour. The broker holds a retained status per vehicle,
with a last will of ``offline`` (sent by the broker 1.5 ``keepalive`` periods after the vehicle
went silent).
"""

from __future__ import annotations

import json
import threading
import time
import uuid
from typing import Any

from ringdot.errors import DeviceError
from ringdot.fleet.topics import BrokerUrl, pose_message, status_message
from ringdot.jsonable import jsonable
from ringdot.localization.localizer import FrameResult

STATUS_PERIOD_S = 1.0


def _payload(message: dict[str, Any]) -> bytes:
    return json.dumps(jsonable(message), separators=(",", ":"), allow_nan=False).encode()


def make_client(url: BrokerUrl, client_id: str) -> Any:
    """A paho client (MQTT 3.1.1, callback API 2) with the URL's credentials."""
    import paho.mqtt.client as mqtt

    client = mqtt.Client(
        callback_api_version=mqtt.CallbackAPIVersion.VERSION2,
        client_id=client_id,
        protocol=mqtt.MQTTv311,
    )
    if url.username is not None:
        client.username_pw_set(url.username, url.password)
    return client


class MqttPoseSink:
    """Publishes each frame's pose (and a periodic retained status) for one vehicle."""

    def __init__(
        self,
        url: BrokerUrl,
        vehicle: str,
        *,
        queue: int = 300,
        connect_timeout: float = 5.0,
        max_backoff: float = 10.0,
        flush_timeout: float = 5.0,
        keepalive: int = 10,
    ) -> None:
        self.url = url
        self.vehicle = vehicle
        self.flush_timeout = flush_timeout
        self.frames = 0
        self.poses = 0
        self.dropped = 0
        self._last_status = 0.0
        self._connected = threading.Event()
        self._refused: str | None = None
        self._first = True  # until the first connection: a failure ends the run
        client = make_client(url, f"ringdot-{vehicle}-{uuid.uuid4().hex[:8]}")
        client.max_queued_messages_set(queue)
        client.reconnect_delay_set(min_delay=1, max_delay=max(1, int(max_backoff)))
        client.will_set(
            url.status_topic(vehicle), _payload(status_message(vehicle, "offline")), 1, True
        )
        client.on_connect = self._on_connect
        client.on_connect_fail = self._on_connect_fail
        client.on_disconnect = self._on_disconnect
        self._client = client
        try:
            client.connect_async(url.host, url.port, keepalive=keepalive)
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{url}: cannot connect to the MQTT broker ({exc})") from None
        client.loop_start()
        if not self._connected.wait(connect_timeout) or self._refused:
            why = self._refused or f"no answer within {connect_timeout:g} s"
            self._stop()
            raise DeviceError(f"{url}: cannot connect to the MQTT broker ({why})")
        self._first = False

    # paho's network thread
    def _on_connect(self, client: Any, userdata: Any, flags: Any, reason: Any, props: Any) -> None:
        if reason.is_failure:
            self._refused = str(reason)
        self._connected.set()
        if not reason.is_failure:  # a reconnect: the status the broker kept may be "offline"
            self._status("running")

    def _on_connect_fail(self, client: Any, userdata: Any) -> None:
        if self._first:  # later failures are retried by the network thread
            self._refused = "connection refused or broker unreachable"
            self._connected.set()

    def _on_disconnect(
        self, client: Any, userdata: Any, flags: Any, reason: Any, props: Any
    ) -> None:
        self._connected.clear()

    @property
    def connected(self) -> bool:
        return self._connected.is_set() and self._refused is None

    def _publish(self, topic: str, message: dict[str, Any], retain: bool = False) -> Any:
        import paho.mqtt.client as mqtt

        info = self._client.publish(topic, _payload(message), qos=1, retain=retain)
        if info.rc == mqtt.MQTT_ERR_QUEUE_SIZE:
            self.dropped += 1
        return info

    def _status(self, state: str) -> Any:
        self._last_status = time.monotonic()
        msg = status_message(self.vehicle, state, self.frames, self.poses, self.dropped)
        return self._publish(self.url.status_topic(self.vehicle), msg, retain=True)

    def write(self, result: FrameResult) -> None:
        record = result.record()
        self.frames += 1
        if record.get("x") is not None:
            self.poses += 1
        self._publish(self.url.pose_topic(self.vehicle), pose_message(self.vehicle, record))
        if time.monotonic() - self._last_status >= STATUS_PERIOD_S:
            self._status("running")

    def _finish(self, state: str) -> None:
        last = self._status(state)  # QoS 1 on one connection: acknowledged after the poses
        if self.connected:
            try:
                last.wait_for_publish(self.flush_timeout)
            except (RuntimeError, ValueError):  # dropped by a full queue or a lost connection
                pass
        self._client.disconnect()  # a clean goodbye: the broker drops the "offline" will
        self._stop()

    def _stop(self) -> None:
        self._client.loop_stop()

    def close(self) -> None:
        self._finish("finished")

    def abort(self) -> None:
        self._finish("failed")
