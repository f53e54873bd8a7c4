"""MQTT with a real broker (Mosquitto on loopback, tests/support/mosquitto.py):

- two vehicles (``ringdot run --mqtt ... --vehicle``) recorded by one ``ringdot fleet record``:
  every frame's pose of each vehicle arrives, in order, with the status messages;
- the publisher survives a broker restart: poses written while the broker is down are queued and
  delivered after the reconnect; a full queue drops and counts;
- the retained status says ``finished`` after a run and the last will says ``offline`` when a
  vehicle disappears;
- no broker: one line within the connect timeout.
"""

from __future__ import annotations

import json
import subprocess
import threading
import time

import pytest
from support.builds import ROOT
from support.cli import PYTHON_BIN, ringdot
from support.example_run import render_example, run_args
from support.mosquitto import Mosquitto, free_port

FRAMES = 50


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mqtt")
    return folder, render_example(folder, duration=2.0)


@pytest.fixture
def broker(tmp_path):
    b = Mosquitto(tmp_path)
    yield b
    b.stop()


@pytest.fixture(scope="module")
def results(example):
    """Frame results of the example (in process), to feed a sink directly."""
    from ringdot.camera import load as load_camera
    from ringdot.formats.site import read_site
    from ringdot.localization import ResultList, run_video
    from ringdot.vision.sources import open_source

    _, video = example
    ex = ROOT / "examples"
    out = ResultList()
    run_video(
        open_source(video=str(video), fps=30.0),
        read_site(ex / "site.yaml"),
        load_camera(ex / "camera.yaml"),
        sinks=[out],
        progress=None,
    )
    return out


class Subscriber:
    """A plain paho subscriber collecting (topic, payload dict, retained)."""

    def __init__(self, port: int, topic: str) -> None:
        import paho.mqtt.client as mqtt

        self.messages: list[tuple[str, dict, bool]] = []
        self._ready = threading.Event()
        c = mqtt.Client(callback_api_version=mqtt.CallbackAPIVersion.VERSION2)
        c.on_connect = lambda cl, *a: cl.subscribe(topic, 1)
        c.on_subscribe = lambda *a: self._ready.set()
        c.on_message = lambda cl, ud, m: self.messages.append(
            (m.topic, json.loads(m.payload), bool(m.retain))
        )
        c.connect("127.0.0.1", port)
        c.loop_start()
        assert self._ready.wait(5)
        self.client = c

    def wait_for(self, predicate, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while not predicate(self.messages):
            assert time.monotonic() < deadline, f"timed out; got {len(self.messages)} messages"
            time.sleep(0.02)

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()


def test_two_vehicles_recorded_by_fleet_record(example, broker, tmp_path):
    _, video = example
    fleet_out = tmp_path / "fleet.jsonl"
    recorder = subprocess.Popen(
        [str(PYTHON_BIN / "ringdot"), "fleet", "record", "--mqtt", broker.url(), "--out",
         str(fleet_out), "--until-finished", "2", "--duration", "120", "--json"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert "listening on" in recorder.stderr.readline()
        runs = [
            subprocess.Popen(
                [
                    str(PYTHON_BIN / "ringdot"),
                    *run_args(
                        video,
                        "--mqtt",
                        broker.url(),
                        "--vehicle",
                        name,
                        "--max-frames",
                        str(FRAMES),
                        "--out",
                        str(tmp_path / f"{name}.jsonl"),
                    ),
                ],
                cwd=ROOT,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )  # fmt: skip
            for name in ("forklift-1", "forklift-2")
        ]
        for run in runs:
            _, err = run.communicate(timeout=120)
            assert run.returncode == 0, err
        stdout, err = recorder.communicate(timeout=60)
    finally:
        for p in [recorder, *locals().get("runs", [])]:
            if p.poll() is None:
                p.kill()
                p.communicate()
    assert recorder.returncode == 0, err
    summary = json.loads(stdout)
    assert summary["vehicles"] == {
        "forklift-1": {"poses": FRAMES, "state": "finished"},
        "forklift-2": {"poses": FRAMES, "state": "finished"},
    }
    lines = [json.loads(x) for x in fleet_out.read_text().splitlines()]
    for name in ("forklift-1", "forklift-2"):
        poses = [r["message"] for r in lines if r["vehicle"] == name and r["kind"] == "pose"]
        local = [json.loads(x) for x in (tmp_path / f"{name}.jsonl").read_text().splitlines()]
        assert [p["frame"] for p in poses] == list(range(FRAMES))
        for p, q in zip(poses, local, strict=True):  # the message is the poses record + 3 keys
            assert p.pop("schema") == "ringdot.pose/1" and p.pop("vehicle") == name
            assert isinstance(p.pop("time"), float) and p == q
        states = [
            r["message"]["state"] for r in lines if r["vehicle"] == name and r["kind"] == "status"
        ]
        assert states[0] == "running" and states[-1] == "finished"
        assert any(p["x"] is not None and p["covariance"] for p in poses)


def test_poses_queued_while_the_broker_is_down_arrive_after_the_reconnect(
    broker, results, tmp_path
):
    from ringdot.fleet.topics import parse_broker_url
    from ringdot.localization.mqtt_sink import MqttPoseSink

    url = parse_broker_url(broker.url())
    sink = MqttPoseSink(url, "v1", queue=1000, max_backoff=1)
    for res in results[:5]:
        sink.write(res)
    broker.stop()
    time.sleep(0.3)
    for res in results[5:15]:  # written while disconnected: kept in the bounded queue
        sink.write(res)
    broker.start()  # same port
    sub = Subscriber(broker.port, "ringdot/v1/pose")
    sub.wait_for(lambda m: len({x[1]["frame"] for x in m}) >= 10, timeout=20)
    frames = sorted({x[1]["frame"] for x in sub.messages})
    assert frames[-10:] == [r.frame for r in results[5:15]]
    sink.close()
    sub.close()


def test_a_full_queue_drops_and_counts(tmp_path, results):
    from ringdot.fleet.topics import parse_broker_url
    from ringdot.localization.mqtt_sink import MqttPoseSink

    b = Mosquitto(tmp_path)
    try:
        sink = MqttPoseSink(parse_broker_url(b.url()), "v2", queue=4, flush_timeout=0.5)
        b.stop()
        time.sleep(0.3)
        for res in results[:20]:
            sink.write(res)
        assert sink.dropped >= 20 - 4
        sink.abort()
    finally:
        b.stop()


def test_status_is_retained_and_the_last_will_says_offline(broker, results):
    from ringdot.fleet.topics import parse_broker_url
    from ringdot.localization.mqtt_sink import MqttPoseSink

    url = parse_broker_url(broker.url())
    done = MqttPoseSink(url, "done")
    for res in results[:3]:
        done.write(res)
    done.close()
    vanish = (  # a vehicle process that dies without a DISCONNECT (power cut, crash)
        "import os, sys; from ringdot.fleet.topics import parse_broker_url; "
        "from ringdot.localization.mqtt_sink import MqttPoseSink; "
        "MqttPoseSink(parse_broker_url(sys.argv[1]), 'gone', keepalive=1); os._exit(0)"
    )
    subprocess.run([str(PYTHON_BIN / "python"), "-c", vanish, broker.url()], check=True, timeout=30)
    sub = Subscriber(broker.port, "ringdot/+/status")  # subscribed after both: retained messages
    sub.wait_for(
        lambda m: (
            {t for t, msg, _ in m if msg["state"] in ("finished", "offline")}
            >= {"ringdot/done/status", "ringdot/gone/status"}
        ),
        timeout=20,  # the broker notices the lost client after 1.5 keep-alive periods
    )
    last = {t: (msg, r) for t, msg, r in sub.messages}
    assert last["ringdot/done/status"][0]["state"] == "finished"
    assert last["ringdot/done/status"][0]["frames"] == 3
    assert last["ringdot/gone/status"][0]["state"] == "offline"
    sub.close()


def test_no_broker_is_one_line_within_the_timeout(example):
    _, video = example
    start = time.monotonic()
    url = f"mqtt://127.0.0.1:{free_port()}/ringdot"
    res = ringdot(*run_args(video, "--mqtt", url, "--max-frames", "3"))
    assert res.returncode == 2 and res.stderr.count("\n") == 1
    assert "cannot connect to the MQTT broker" in res.stderr and url in res.stderr
    assert time.monotonic() - start < 5
    res = ringdot("fleet", "record", "--mqtt", url, "--out", "-", "--connect-timeout", "1")
    assert res.returncode == 2 and "cannot subscribe" in res.stderr


@pytest.mark.parametrize(
    "url, why",
    [
        ("http://h/t", "only plain mqtt://"),
        ("mqtt://h:1883", "expected a topic"),
        ("mqtt://h/a/#", "without wildcards"),
        ("mqtt://h:99999/t", "expected mqtt://"),
    ],
)
def test_bad_broker_urls(example, url, why):
    _, video = example
    res = ringdot(*run_args(video, "--mqtt", url))
    assert res.returncode == 2 and why in res.stderr and res.stderr.count("\n") == 1
    res = ringdot(*run_args(video, "--mqtt", "mqtt://h/t", "--vehicle", "a/b"))
    assert res.returncode == 2 and "--vehicle" in res.stderr
