"""One coding of SPEC §3 as data: :class:`Coding` says how a coding encodes, which light each symbol
makes, how long its packet is, which timing and LED keys it runs with, how it is decoded, and the
traits the tracker needs.

Each coding module (``rupsook``, ``tupsook``, ``upsook``, ``ufsook``, ``lookup``, ``service``)
defines one or more ``Coding`` values; :mod:`ringdot.protocol.registry` collects them by name. A
coding module imports base modules only (packet, detection, timing, this one), never the registry.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ringdot.errors import RingdotError
from ringdot.protocol.detection import Decoder, Detection
from ringdot.protocol.packet import LED_KEYS, Wave

#: ``(fps, bits, header, spb, carrier_n) -> (symbol period in s, carrier_n)``: the default design of
# a coding for a camera at ``fps`` (SPEC §6.1); ``spb`` / ``carrier_n`` None mean the coding's own
# defaults
TimingDesign = Callable[[float, int, str, "float | None", "int | None"], tuple[float, int]]


def _never_dark(bits: int) -> int:
    return 0


@dataclass(frozen=True)
class Coding:
    """A coding of SPEC §3 and everything the host derives from its name.

    ``symbols(beacon_id, bits, header)``: the packet's symbol string (SPEC §3, validated);
    ``waves(carrier_n)``: symbol → :class:`~ringdot.protocol.packet.Wave`;
    ``packet_length(bits, header)``: M; ``design_timing``: see :data:`TimingDesign`;
    ``decoder(bits, header, *, window, gamma, threshold, **kw)``: a streaming decoder (None: the
    coding carries no ID); ``batch_decode(samples, bits, **kw)``: an optional vectorized decoder
    returning exactly what the streaming one does.

    Traits: ``headers`` the coding accepts (the first is used when another is asked for, so a
    program's header only matters where it changes the packet); ``fixed_led_keys`` keys the coding
    is defined on whatever the program says (TUPSOOK: the X/Y keys, SPEC §3.2);
    ``default_led_keys`` when a site does not say; ``always_visible`` the beacon is never dark, so a
    frame without its blob is an occlusion; ``signal`` the per-frame scalar its decoder reads
    (``intensity`` or blob ``area``); ``dark_frames(bits)`` the longest run of frames in which a
    single-LED beacon of this coding can be dark (0: never dark enough to matter); ``hf_header``
    the packet starts with an HF header, whose samples' spread the decoder bounds when it is given
    the camera's ``exposure_s`` and the header's ``hf_period_s``.
    """

    name: str
    symbols: Callable[[int, int, str], str]
    waves: Callable[[int], Mapping[str, Wave]]
    packet_length: Callable[[int, str], int]
    design_timing: TimingDesign
    decoder: Callable[..., Decoder] | None = None
    batch_decode: Callable[..., list[Detection]] | None = None
    headers: tuple[str, ...] = ("long",)
    fixed_led_keys: str | None = None
    default_led_keys: str = "both"
    always_visible: bool = False
    signal: str = "intensity"
    dark_frames: Callable[[int], int] = _never_dark
    hf_header: bool = False

    def __post_init__(self) -> None:
        for keys in (self.fixed_led_keys, self.default_led_keys):
            if keys is not None and keys not in LED_KEYS:
                raise RingdotError(f"coding {self.name}: led_keys {keys!r} not in {LED_KEYS}")
        if self.signal not in ("intensity", "area"):
            raise RingdotError(f"coding {self.name}: signal must be intensity or area")

    @property
    def carries_id(self) -> bool:
        return self.decoder is not None

    def wave(self, symbol: str, carrier_n: int) -> Wave:
        """What ``symbol`` does on the logical channel at carrier multiple ``carrier_n``."""
        try:
            return self.waves(carrier_n)[symbol]
        except KeyError:
            raise RingdotError(f"symbol {symbol!r} does not exist in coding {self.name}") from None

    def effective_header(self, header: str) -> str:
        return header if header in self.headers else self.headers[0]

    def effective_led_keys(self, led_keys: str | None) -> str:
        """The keys a beacon of this coding runs with when asked for ``led_keys`` (None: unset)."""
        if self.fixed_led_keys is not None:
            return self.fixed_led_keys
        return self.default_led_keys if led_keys is None else led_keys
