"""Beacon timing: symbol period in Q16 timer ticks, carrier multiple and header half period (SPEC
§1, §4).

The symbol period ``P`` is stored as an integer number of 2^-16 timer ticks so that the firmware can
generate edges without drift (SPEC §4). Each coding's default timing for a camera frame rate is
:func:`ringdot.protocol.program.default_timing` (SPEC §6.1).
"""

from __future__ import annotations

from dataclasses import dataclass

from ringdot.errors import RingdotError

Q16 = 1 << 16
#: default clock of the ATmega328P beacon board
DEFAULT_CLOCK_HZ = 16e6
#: default frame rate the timing defaults are designed for
DEFAULT_FPS = 30.0


def _q16_from_seconds(period_s: float, clock_hz: float) -> int:
    if not (period_s > 0.0) or period_s != period_s:
        raise RingdotError(f"symbol period must be positive, got {period_s!r} s")
    if not (clock_hz > 0.0):
        raise RingdotError(f"clock_hz must be positive, got {clock_hz!r}")
    return int(round(period_s * clock_hz * Q16))


@dataclass(frozen=True)
class Timing:
    """Timing of a beacon program.

    ``symbol_period_q16``: symbol period P in units of 2^-16 timer tick; ``carrier_n``: carrier
    multiple n (chips per symbol follow from it, SPEC §3); ``hf_half_period``: half period of the HF
    header wave in ticks.
    """

    clock_hz: float = DEFAULT_CLOCK_HZ
    symbol_period_q16: int = int(round(DEFAULT_CLOCK_HZ / DEFAULT_FPS * Q16))
    carrier_n: int = 4
    hf_half_period: int = 400

    def __post_init__(self) -> None:
        if not (isinstance(self.clock_hz, (int, float)) and self.clock_hz > 0):
            raise RingdotError(f"timing: clock_hz must be positive, got {self.clock_hz!r}")
        if int(self.symbol_period_q16) != self.symbol_period_q16 or self.symbol_period_q16 < Q16:
            raise RingdotError(
                "timing: symbol_period_q16 must be an integer of at least 65536 (one tick), "
                f"got {self.symbol_period_q16!r}"
            )
        if int(self.symbol_period_q16) >= 1 << 62:
            raise RingdotError(f"timing: symbol_period_q16 too large: {self.symbol_period_q16}")
        if int(self.carrier_n) != self.carrier_n or not 1 <= self.carrier_n <= 1000:
            raise RingdotError(
                f"timing: carrier_n must be an integer in 1..1000, got {self.carrier_n!r}"
            )
        if int(self.hf_half_period) != self.hf_half_period or self.hf_half_period < 1:
            raise RingdotError(
                "timing: hf_half_period must be a positive integer (ticks), "
                f"got {self.hf_half_period!r}"
            )
        object.__setattr__(self, "symbol_period_q16", int(self.symbol_period_q16))
        object.__setattr__(self, "carrier_n", int(self.carrier_n))
        object.__setattr__(self, "hf_half_period", int(self.hf_half_period))

    @property
    def symbol_period_s(self) -> float:
        """Symbol period P in seconds."""
        return self.symbol_period_q16 / (Q16 * self.clock_hz)

    @property
    def symbol_period_ticks(self) -> float:
        """Symbol period P in (fractional) timer ticks."""
        return self.symbol_period_q16 / Q16

    @property
    def hf_frequency_hz(self) -> float:
        """Frequency of the HF header wave."""
        return self.clock_hz / (2 * self.hf_half_period)

    @classmethod
    def from_seconds(
        cls,
        symbol_period_s: float,
        clock_hz: float = DEFAULT_CLOCK_HZ,
        carrier_n: int = 4,
        hf_half_period: int = 400,
    ) -> Timing:
        """Timing whose symbol period is ``symbol_period_s`` rounded to the nearest 2^-16 tick."""
        q = _q16_from_seconds(symbol_period_s, clock_hz)
        return cls(
            clock_hz=clock_hz,
            symbol_period_q16=q,
            carrier_n=carrier_n,
            hf_half_period=hf_half_period,
        )

    def as_dict(self) -> dict[str, float | int]:
        return {
            "clock_hz": self.clock_hz,
            "symbol_period_q16": self.symbol_period_q16,
            "symbol_period_s": self.symbol_period_s,
            "carrier_n": self.carrier_n,
            "hf_half_period": self.hf_half_period,
        }
