"""The SPB bench's closed loop (dissertation §5.3.3): read frames from a sample source until the
pattern SPB is known well enough (:func:`measure_source`), and correct a beacon's symbol period
until the protocol SPB is on target (:func:`calibrate`).

The formulas (pattern ↔ protocol SPB for odd/even M, eq. 5.3/5.21, the estimators of eq. 5.24)
are in :mod:`ringdot.analysis.spb`; the sources are in :mod:`ringdot.device.spb_sources` and, for
the simulated camera, :mod:`ringdot.sim.spb_camera`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ringdot.analysis.spb import (
    SpbError,
    SpbMeasurement,
    measure,
    pattern_spb_from_protocol,
    protocol_spb_from_ratio,
    unfold_frame_ratio,
)
from ringdot.errors import RingdotError
from ringdot.protocol.packet import check_bits
from ringdot.protocol.rupsook import packet_length

# -----------------------------------------------------------------------------------------------
# bench loop


def measure_source(
    source: Any,
    m_symbols: int | None,
    goal: float | None = None,
    min_frames: int = 40,
    max_frames: int = 600,
    chunk: int = 30,
    fps: float | None = None,
) -> tuple[SpbMeasurement, np.ndarray]:
    """Read frames from a :class:`~ringdot.device.spb_sources.SampleSource` until good enough.

    Reading stops when the best estimate's uncertainty (protocol SPB when ``m_symbols`` is known)
    is at most ``goal``, or after ``max_frames``.

    Returns the measurement and the samples it used. ``source.start()`` is called first, so no frame
    from before the call (an old beacon setting) is used.

    """
    source.start()
    x = np.empty(0)
    last_error: SpbError | None = None
    result: SpbMeasurement | None = None
    while x.size < max_frames:
        want = min(max(chunk, min_frames - x.size), max_frames - x.size)
        got = np.asarray(source.read(want), dtype=float)
        x = np.concatenate((x, got))
        if x.size >= min_frames:
            try:
                result = measure(x, m_symbols=m_symbols, fps=fps or getattr(source, "fps", None))
                last_error = None
            except SpbError as exc:
                last_error = exc
                result = None
            if result is not None and goal is not None:
                u = (
                    result.protocol_uncertainty()
                    if m_symbols is not None
                    else result.best.uncertainty
                )
                if u is not None and u <= goal:
                    break
        if got.size < want:
            break  # finite source exhausted
    if result is None:
        if last_error is not None:
            raise last_error
        raise SpbError(f"only {x.size} frames available; need at least {min_frames}")
    return result, x


@dataclass
class CalibrationStep:
    """One iteration of ``ringdot spb calibrate``."""

    step: int
    symbol_period: int
    symbol_period_s: float | None
    spb_pattern: float
    spb_protocol: float
    uncertainty: float
    frames: int
    error: float
    #: the camera's real frame rate implied by the measurement, 1/(x·T_B) (informative)
    camera_fps: float | None = None
    new_symbol_period: int | None = None

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class CalibrationResult:
    target: float
    tolerance: float
    steps: list[CalibrationStep]
    converged: bool
    saved: bool
    final_symbol_period: int
    restored_coding: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "target": self.target,
            "tolerance": self.tolerance,
            "converged": self.converged,
            "saved": self.saved,
            "final_symbol_period": self.final_symbol_period,
            "restored_coding": self.restored_coding,
            "steps": [s.as_dict() for s in self.steps],
        }


def calibrate(
    client: Any,
    source: Any,
    target: float,
    tolerance: float = 0.02,
    max_steps: int = 6,
    max_frames: int = 900,
    restore_coding: str | None = None,
    on_step: Any = None,
) -> CalibrationResult:
    """Closed loop of the SPB bench (§5.3.3): spb pattern, measure, correct ``symbol_period``.

    Repeats until on target, then restores the coding, applies and saves.

    ``client`` is a :class:`~ringdot.device.modbus_client.BeaconClient` (or anything with ``read``,
    ``read_raw``, ``write``, ``write_raw``, ``apply``, ``save``). The loop ends when the measured
    protocol SPB is within ``tolerance`` of ``target`` including its uncertainty. If it cannot
    converge, or anything fails, the original coding is restored and applied (best effort) and
    nothing is saved.

    """
    from ringdot.device.register_values import physical, register

    if tolerance <= 0:
        raise RingdotError(f"--tolerance: expected a positive number, got {tolerance:g}")
    bits = check_bits(int(client.read_raw("id_bits")))
    header = str(client.read("header"))
    m = packet_length(bits, header)
    pattern_spb_from_protocol(target, m)  # validates the target (> 2)
    coding = str(client.read("coding"))
    original = restore_coding or (coding if coding != "spb" else "rupsook")
    period = int(client.read_raw("symbol_period"))
    fps_nominal = physical(register("fps_nominal"), int(client.read_raw("fps_nominal"))) or 30.0
    reg = register("symbol_period")
    steps: list[CalibrationStep] = []
    converged = False
    saved = False
    try:
        client.write("coding", "spb")
        client.apply()
        for i in range(1, max_steps + 1):
            meas, _ = measure_source(source, m, goal=tolerance / 4.0, max_frames=max_frames)
            period_s = physical(reg, period) or 1.0
            ratio_nominal = 1.0 / (fps_nominal * period_s)
            # T_CAM/T_B unfolded with the nominal frame rate, so a setting with c outside (0, 1) is
            # still read
            ratio = unfold_frame_ratio(meas.spb_pattern, ratio_nominal)
            spb_p = protocol_spb_from_ratio(ratio, m)
            # half-width: the pattern interval mapped through the same unfolding
            lo = unfold_frame_ratio(meas.spb_pattern - meas.best.uncertainty, ratio_nominal)
            hi = unfold_frame_ratio(meas.spb_pattern + meas.best.uncertainty, ratio_nominal)
            u = max(abs(protocol_spb_from_ratio(r, m) - spb_p) for r in (lo, hi))
            step = CalibrationStep(
                step=i,
                symbol_period=period,
                symbol_period_s=physical(reg, period),
                spb_pattern=meas.spb_pattern,
                spb_protocol=spb_p,
                uncertainty=u,
                frames=meas.fit.frames,
                error=spb_p - target,
                camera_fps=1.0 / (ratio * period_s),
            )
            steps.append(step)
            if abs(spb_p - target) + u <= tolerance:
                converged = True
                if on_step:
                    on_step(step)
                break
            # eq. 5.3 with the measured T_CAM = x·T_B: T_B' = x·T_B/(M + 2/target)
            new_period = int(round(period * ratio / (m + 2.0 / target)))
            if not reg.accepts(new_period):
                raise RingdotError(
                    f"symbol_period correction {new_period} is outside the register range"
                )
            step.new_symbol_period = new_period
            if on_step:
                on_step(step)
            client.write_raw("symbol_period", new_period)
            client.apply()
            period = new_period
    except BaseException:
        _restore(client, original)
        raise
    client.write("coding", original)
    client.apply()
    if converged:
        client.save()
        saved = True
    return CalibrationResult(
        target=target,
        tolerance=tolerance,
        steps=steps,
        converged=converged,
        saved=saved,
        final_symbol_period=period,
        restored_coding=original,
    )


def _restore(client: Any, coding: str) -> None:
    try:
        client.write("coding", coding)
        client.apply()
    except Exception:  # noqa: BLE001 - best effort on the way out; the original error is what matters
        pass
