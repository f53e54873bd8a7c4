"""Live SPB monitoring in ``ringdot run`` on a rendered drive (demo warehouse, encoder-driven
beacons): two beacons' clocks are off by +2500 and -1000 ppm. The detections carry each track's
SPB measured from its normal RUPSOOK packets, the summary gives every beacon's SPB within 0.02 of
the value its clock implies (eq. 5.3, 5.21), and the beacon pushed out of the robust band
(eq. 5.14) is warned about."""

from __future__ import annotations

import dataclasses
import json

import pytest
from ringdot.cli.main import main
from ringdot.demo.run import make_renderer
from ringdot.demo.scenario import warehouse
from ringdot.formats.camera import write_camera
from ringdot.formats.site import write_site
from ringdot.protocol.rupsook import packet_length
from ringdot.sim.frame_writer import render_to
from ringdot.sim.sources import encoder_sources

CLOCK_ERROR = {57: 2500e-6, 150: -1000e-6}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("spb")
    sc = warehouse(short=True, seed=5)
    sc = dataclasses.replace(
        sc, duration=5.0, settings=dataclasses.replace(sc.settings, jitter_s=0.0)
    )
    renderer = make_renderer(sc, encoder_sources(sc.site))
    for bid, err in CLOCK_ERROR.items():
        renderer.clock_rate[bid] = 1.0 + err
    write_site(sc.site, tmp / "site.yaml")
    write_camera(sc.camera, tmp / "camera.yaml")
    video = render_to(renderer, tmp / "v.mkv", progress_bar=False)
    m = packet_length(sc.site.protocol.bits, sc.site.protocol.header)
    expected = {}
    for b in sc.site.beacons:
        t_b = sc.site.program_of(b.id).timing.symbol_period_s
        expected[b.id] = 2.0 / (renderer.clock_rate[b.id] / (renderer.fps * t_b) - m)
    return tmp, video, expected


def test_run_reports_each_beacons_spb_and_warns_outside_the_band(rendered, capsys):
    tmp, video, expected = rendered
    argv = ["run", "--video", str(video), "--camera-model", str(tmp / "camera.yaml"), "--site",
            str(tmp / "site.yaml"), "--out", str(tmp / "p.jsonl"), "--detections",
            str(tmp / "d.jsonl")]  # fmt: skip
    assert main([*argv, "--json"]) == 0
    spb = json.loads(capsys.readouterr().out)["spb"]
    assert set(spb["beacons"]) == {str(i) for i in expected}
    for bid, want in expected.items():
        got = spb["beacons"][str(bid)]
        assert got["spb"] == pytest.approx(want, abs=0.02), bid  # the fold grid: ~0.01
        low, high = got["band"]
        assert got["status"] in (("outside",) if not low < want < high else ("ok", "unknown"))
    assert expected[57] < spb["beacons"]["57"]["band"][0]  # the +2500 ppm clock leaves the band
    assert len(spb["warnings"]) == 1 and spb["warnings"][0].startswith("beacon 57: SPB 3.2")
    tracks = [t for line in (tmp / "d.jsonl").read_text().splitlines()
              for t in json.loads(line)["tracks"] if t.get("spb") is not None]  # fmt: skip
    assert tracks and all(t["id"] is not None for t in tracks)
    assert all(abs(t["spb"] - expected[t["id"]]) < 0.03 for t in tracks)
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "ringdot: warning: beacon 57: SPB" in err and "outside the robust band" in err
