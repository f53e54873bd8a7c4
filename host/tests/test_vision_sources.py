"""Frame sources: timestamps, indices and dropped-frame detection; detections JSONL round trip."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from ringdot.errors import FormatError, RingdotError
from ringdot.vision.sources import (
    GapDetector,
    ImageFolderSource,
    IteratorSource,
    VideoCaptureSource,
    open_source,
)


def test_gap_detector_counts_index_and_timestamp_gaps() -> None:
    g = GapDetector(fps=30.0)
    assert [g.check(i, i / 30) for i in range(3)] == [0, 0, 0]
    assert g.check(5, 5 / 30) == 2  # index gap
    assert g.check(6, 6 / 30 + 1e-4) == 0  # jitter is not a gap
    assert (
        g.check(7, 9 / 30) == 2
    )  # timestamp gap with consecutive indices (camera without counter)
    assert g.total == 4 and g.events == [(5, 2), (7, 2)]


def test_iterator_source_adapts_renderer_tuples_and_reports_gaps() -> None:
    img = np.zeros((4, 4), np.uint8)
    items = [(i, i / 60, img, {"truth": i}) for i in (0, 1, 2, 4, 5)]
    frames = list(IteratorSource(items, fps=60.0))
    assert [f.index for f in frames] == [0, 1, 2, 4, 5]
    assert [f.dropped_before for f in frames] == [0, 0, 0, 1, 0]
    with pytest.raises(RingdotError):
        list(IteratorSource([(0, 0.0)]))


def test_image_folder_source_orders_naturally_and_finds_missing_files(tmp_path) -> None:
    for i in (0, 1, 2, 3, 5, 10):
        img = np.full((8, 8), i, np.uint8)
        cv2.imwrite(str(tmp_path / f"frame{i}.png"), img)
    (tmp_path / "timestamps.txt").write_text("index,t\n0,0.0\n1,0.1\n2,0.2\n3,0.3\n5,0.5\n10,1.0\n")
    src = ImageFolderSource(tmp_path, fps=10.0)
    frames = list(src)
    assert [f.index for f in frames] == [0, 1, 2, 3, 5, 10]
    assert [f.t for f in frames] == [0.0, 0.1, 0.2, 0.3, 0.5, 1.0]
    assert [int(f.image[0, 0]) for f in frames] == [0, 1, 2, 3, 5, 10]
    assert src.gaps.total == 1 + 4
    assert isinstance(open_source(video=str(tmp_path)), ImageFolderSource)


def test_video_file_source_reads_frames_with_timestamps(tmp_path) -> None:
    path = tmp_path / "v.mkv"
    wr = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 25.0, (32, 24), False)
    assert wr.isOpened()
    for i in range(6):
        wr.write(np.full((24, 32), 20 * i, np.uint8))
    wr.release()
    src = VideoCaptureSource(str(path))
    frames = list(src)
    src.close()
    assert len(frames) == 6
    assert [f.index for f in frames] == list(range(6))
    assert frames[-1].t == pytest.approx(5 / 25, abs=1e-3)
    assert frames[3].image.ndim == 2 and int(frames[3].image[5, 5]) == 60
    assert src.gaps.total == 0


def test_source_errors_are_user_errors(tmp_path) -> None:
    with pytest.raises(RingdotError):
        VideoCaptureSource(str(tmp_path / "missing.mkv"))
    with pytest.raises(RingdotError):
        ImageFolderSource(tmp_path)  # empty folder
    with pytest.raises(RingdotError):
        open_source()
    (tmp_path / "bad").mkdir()
    cv2.imwrite(str(tmp_path / "bad" / "0.png"), np.zeros((2, 2), np.uint8))
    (tmp_path / "bad" / "timestamps.txt").write_text("0,zero\n")
    with pytest.raises(FormatError, match="timestamps.txt:1"):
        ImageFolderSource(tmp_path / "bad")
