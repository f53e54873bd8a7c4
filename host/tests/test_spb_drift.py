"""The live SPB drift monitor: a beacon whose clock drifts, decoded from its normal RUPSOOK
packets by the frame-rate-adaptive decoder, has its real SPB tracked and is reported before it
leaves the robust band of eq. 5.14; the band; the detections field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.analysis.spb import c_range
from ringdot.analysis.spb_drift import SpbBand, SpbDriftMonitor, robust_spb_band
from ringdot.errors import FormatError
from ringdot.formats.detections import read_detections, write_detections
from ringdot.protocol.program import default_timing, encode
from ringdot.protocol.rate_adaptive import RateAdaptiveRupsookDecoder
from ringdot.protocol.rupsook import packet_length
from ringdot.protocol.trace import EdgeTrace
from ringdot.vision.detections import FrameDetections, TrackRecord

FPS, BITS, HEADER, BID = 30.0, 9, "long", 123
EXPOSURE = 1e-4


def _drifting_beacon(kappa: float, seconds: float, seed: int = 0):
    """Samples of a beacon whose clock rate grows by ``kappa`` per second, its true SPB(t)."""
    timing = default_timing("rupsook", FPS, BITS, HEADER)
    tb = timing.symbol_period_s
    m = packet_length(BITS, HEADER)
    packet = encode("rupsook", BID, BITS, header=HEADER, led_keys="both")
    trace = EdgeTrace.from_packet(packet, timing)
    t = np.arange(int(seconds * FPS)) / FPS

    def clock(s):
        return s + 0.5 * kappa * s * s

    x = trace.on_time(clock(t), clock(t + EXPOSURE)).mean(axis=1) / EXPOSURE
    x = x + np.random.default_rng(seed).normal(0.0, 0.03, len(t))

    def true_spb(s):
        return 2.0 / ((1.0 + kappa * s) / (tb * FPS) - m)

    return t, x, tb, true_spb


def test_a_drifting_beacon_is_reported_before_it_leaves_the_band():
    t, x, tb, true_spb = _drifting_beacon(kappa=2e-5, seconds=120.0)
    band = robust_spb_band(tb, EXPOSURE)
    exit_t = next(s for s in t if not band.contains(true_spb(s)))  # about 106 s
    dec = RateAdaptiveRupsookDecoder(BITS, HEADER, fps=FPS, symbol_period_s=tb)
    mon = SpbDriftMonitor(band, horizon_s=60.0)
    first = {}
    errors = []
    for tk, xk in zip(t, x, strict=True):
        dec.push(float(xk), float(tk))
        fit = dec.last_fit
        if dec.locked_rate and fit and fit["id"] == BID:
            mon.add(BID, float(tk), fit["spb"])
            errors.append(fit["spb"] - true_spb(tk))
        if round(tk * FPS) % 15 == 0 and (tr := mon.trend(BID)) is not None:
            first.setdefault(tr.status, float(tk))
    assert len(errors) > 0.9 * len(t)
    # the decoder's SPB lags by ~half its 10 s fold: 5 s x 0.0028/s = 0.014
    assert abs(np.mean(errors)) < 0.02 and np.std(errors) < 0.01
    assert first["ok"] < first["leaving"] < exit_t < first["outside"]
    assert first["leaving"] >= exit_t - 60.0 - 10.0  # not long before the horizon
    assert first["outside"] - exit_t < 6.0
    tr = mon.trend(BID)
    # the line over the whole window: the mean slope of SPB(t) (2/c with c linear in t)
    mean_slope = (true_spb(t[-1]) - true_spb(0.0)) / t[-1]
    assert tr.slope_per_s == pytest.approx(mean_slope, rel=0.05)
    assert "outside the robust band" in tr.warning


def test_steady_beacon_stays_ok_and_outlier_bins_are_ignored():
    band = SpbBand(3.3, 4.0)
    mon = SpbDriftMonitor(band, horizon_s=600.0)
    rng = np.random.default_rng(1)
    for k in range(600):
        mon.add(5, k * 0.1, 3.64 + rng.normal(0.0, 0.003))
    mon.add(5, 30.05, 3.9)  # one wild measurement
    tr = mon.trend(5)
    assert tr.status == "ok" and tr.warning is None
    assert tr.spb == pytest.approx(3.64, abs=0.003) and abs(tr.slope_per_s) < 1e-4
    assert mon.summary()["warnings"] == []
    # too little data: unknown, unless already outside the band
    early = SpbDriftMonitor(band)
    early.add(7, 0.0, 3.2)
    assert early.trend(7).status == "unknown"
    early.add(7, 1.2, 3.21)
    assert early.trend(7).status == "outside"
    assert early.trend(8) is None


def test_the_settling_estimate_of_a_short_clip_is_no_drift():
    # a running fold settles smoothly from 3.60 to 3.64 in the first seconds of a 10 s clip:
    # its bins are correlated, so no trend is fitted before min_span_s
    band = SpbBand(3.3, 4.0)
    mon = SpbDriftMonitor(band)
    for k in range(300):
        s = k / 30.0
        mon.add(9, s, 3.64 - 0.04 * np.exp(-s / 3.0))
    tr = mon.trend(9)
    assert tr.status == "unknown" and tr.warning is None and mon.summary()["warnings"] == []
    for k in range(300, 1500):  # 50 s of the same steady beacon: a trend, and it is flat
        mon.add(9, k / 30.0, 3.64)
    assert mon.trend(9).status == "ok"


def test_robust_band_is_eq_5_14():
    timing = default_timing("rupsook", FPS, BITS, HEADER)
    band = robust_spb_band(timing.symbol_period_s)
    c_min, c_max, _ = c_range(0.0)  # the default link budget has no unsafe width
    assert band.low == pytest.approx(2.0 / c_max) and band.high == pytest.approx(2.0 / c_min)
    wide = robust_spb_band(timing.symbol_period_s, exposure_s=3e-4)
    assert wide.high - wide.low <= band.high - band.low


def test_detections_carry_the_measured_spb(tmp_path):
    frame = FrameDetections(0, 0.0, [TrackRecord(1, 10.0, 20.0, 9, 100.0, 7, True, spb=3.61234),
                                     TrackRecord(2, 11.0, 21.0, 9, 100.0, None)])  # fmt: skip
    write_detections(tmp_path / "d.jsonl", [frame])
    (back,) = read_detections(tmp_path / "d.jsonl")
    assert back.tracks[0].spb == pytest.approx(3.61234) and back.tracks[1].spb is None
    (tmp_path / "bad.jsonl").write_text(
        '{"frame": 0, "t": 0, "tracks": [{"track": 1, "u": 1, "v": 1, "area": 1,'
        ' "intensity": 1, "id": 3, "spb": -1}]}\n'
    )
    with pytest.raises(FormatError, match=r"bad.jsonl:1: tracks\[0\].spb: expected a positive"):
        read_detections(tmp_path / "bad.jsonl")
    assert math.isfinite(back.tracks[0].spb)
