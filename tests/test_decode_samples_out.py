"""``ringdot decode --samples-out DIR``: one samples file per track that ``ringdot protocol decode``
reads and decodes to the track's ID; the folder appears only when the command succeeds."""

from __future__ import annotations

import pytest
from ringdot.formats.samples import read_samples
from support.cli import ringdot
from support.example_run import EXAMPLES, render_example


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return render_example(tmp_path_factory.mktemp("samples"), duration=4.0)


def _decode(video, *extra):
    return ringdot("decode", "--video", str(video), "--camera-model", str(EXAMPLES / "camera.yaml"),
                   "--site", str(EXAMPLES / "site.yaml"), *extra)  # fmt: skip


def test_every_identified_track_decodes_from_its_samples_file(video, tmp_path):
    folder = tmp_path / "samples"
    res = _decode(video, "--out", str(tmp_path / "d.jsonl"), "--samples-out", str(folder))
    assert res.returncode == 0, res.stderr
    files = sorted(folder.iterdir())
    assert len(files) == 6
    for path in files:
        values, fps = read_samples(path)
        assert fps == 30 and len(values) > 60
        header = path.read_text().splitlines()[1]
        assert "coding=rupsook" in header and "signal=intensity" in header
        beacon_id = int(path.name.split("-")[1])
        dec = ringdot("protocol", "decode", "--coding", "rupsook", "--bits", "9",
                      "--samples", str(path), "--json")  # fmt: skip
        assert dec.returncode == 0, dec.stderr
        assert f'"id":{beacon_id}' in dec.stdout.replace(" ", "")


def test_samples_out_wants_a_new_folder_and_appears_only_on_success(video, tmp_path):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "x").write_text("")
    res = _decode(video, "--out", str(tmp_path / "d.jsonl"), "--samples-out", str(busy))
    assert res.returncode == 2 and "new or empty folder" in res.stderr
    res = _decode(tmp_path / "missing.mkv", "--out", str(tmp_path / "d.jsonl"),
                  "--samples-out", str(tmp_path / "new"))  # fmt: skip
    assert res.returncode == 2 and not (tmp_path / "new").exists()
