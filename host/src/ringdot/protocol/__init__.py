"""ringdot.protocol: the codings of SPEC.md — encoders, exact edges, traces, samples files and decoders."""

from ringdot.protocol.edges import end_tick, packet_edges
from ringdot.protocol.packet import (
    CODINGS,
    ID_CODINGS,
    LED_KEYS,
    Packet,
    Segment,
    encode,
    packet_waveform,
)
from ringdot.protocol.timing import Timing, default_timing

__all__ = [
    "CODINGS",
    "ID_CODINGS",
    "LED_KEYS",
    "Packet",
    "Segment",
    "Timing",
    "default_timing",
    "encode",
    "end_tick",
    "packet_edges",
    "packet_waveform",
]
