"""A beacon program (coding, bits, header, LED keys, timing) and what it sends.

:func:`encode` validates a program for one ID and returns its
:class:`~ringdot.protocol.packet.Packet` (SPEC §3); :func:`default_timing` is the timing each
coding uses for a camera at ``fps`` (SPEC §6.1); :class:`Program` bundles both, as
:meth:`ringdot.site.Site.program_of` returns it.
"""

from __future__ import annotations

from dataclasses import dataclass

from ringdot.errors import RingdotError
from ringdot.protocol.packet import HEADERS, LED_KEYS, Packet, check_bits, check_id
from ringdot.protocol.registry import get_coding
from ringdot.protocol.timing import DEFAULT_CLOCK_HZ, DEFAULT_FPS, Timing


def encode(
    coding: str,
    beacon_id: int,
    bits: int,
    *,
    header: str = "long",
    led_keys: str = "ring_dot",
) -> Packet:
    """Encode a program into its packet (SPEC §3).

    ``header`` matters where the coding has several (RUPSOOK: ``long`` = LHHHL, ``short`` = HHHL);
    a coding defined on fixed keys (TUPSOOK) uses them whatever ``led_keys`` says. The service
    patterns (spb, steady, off) take ``beacon_id=0`` and any valid ``bits``.
    """
    c = get_coding(coding)
    if header not in HEADERS:
        raise RingdotError(f"header must be 'long' or 'short', got {header!r}")
    if led_keys not in LED_KEYS:
        raise RingdotError(f"led_keys must be one of {', '.join(LED_KEYS)}, got {led_keys!r}")
    bits = check_bits(bits)
    beacon_id = check_id(beacon_id, bits)
    symbols = c.symbols(beacon_id, bits, header)
    return Packet(
        coding,
        beacon_id,
        bits,
        c.effective_header(header),
        c.effective_led_keys(led_keys),
        symbols,
    )


def default_timing(
    coding: str,
    fps: float = DEFAULT_FPS,
    bits: int = 9,
    header: str = "long",
    *,
    spb: float | None = None,
    carrier_n: int | None = None,
    clock_hz: float = DEFAULT_CLOCK_HZ,
    hf_half_period: int = 400,
) -> Timing:
    """The timing ``coding`` uses for a camera at ``fps`` (SPEC §6.1), rounded to Q16 ticks.

    The symbol period is the coding's ``design_timing``: rupsook/spb/steady/off
    T_B = T_CAM / (M + 2/spb) (eq. 5.3, 5.21; spb defaults to c_opt); tupsook/upsook P = T_CAM
    (eq. 3.2); ufsook P = 2 T_CAM; lookup P = carrier_n / (5.5 f_CAM) (Lookup §III-B).
    """
    c = get_coding(coding)
    if not (fps > 0):
        raise RingdotError(f"fps must be positive, got {fps!r}")
    period, n = c.design_timing(fps, check_bits(bits), header, spb, carrier_n)
    return Timing.from_seconds(
        period, clock_hz=clock_hz, carrier_n=n, hf_half_period=hf_half_period
    )


@dataclass(frozen=True)
class Program:
    """What a beacon runs apart from its ID: coding, B, header, LED keys and timing."""

    coding: str
    bits: int
    header: str
    led_keys: str
    timing: Timing

    def packet(self, beacon_id: int) -> Packet:
        """The packet this program sends for ``beacon_id``."""
        return encode(self.coding, beacon_id, self.bits, header=self.header, led_keys=self.led_keys)
