"""ringdot.protocol: the codings of SPEC.md — encoders, exact edges, traces, samples files and
decoders.

Typical use::

    pkt = encode("rupsook", 37, 9)                      # symbols "LHHHL..."
    ticks, levels = packet_edges(pkt, timing, packets=10)  # exact SPEC §4 edges
    trace = EdgeTrace.from_packet(pkt, timing)           # periodic light of the beacon
    dets = decode_samples("rupsook", 9, samples)         # [Detection(id=37, sample=...), ...]
"""

from ringdot.protocol.decoder import (
    Decoder,
    Detection,
    decode_samples,
    default_confirm,
    make_decoder,
)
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
from ringdot.protocol.samples import read_samples, write_samples
from ringdot.protocol.timing import Timing, default_timing
from ringdot.protocol.trace import EdgeTrace, read_trace, write_trace

__all__ = [
    "CODINGS",
    "ID_CODINGS",
    "LED_KEYS",
    "Decoder",
    "Detection",
    "EdgeTrace",
    "Packet",
    "Segment",
    "Timing",
    "decode_samples",
    "default_confirm",
    "default_timing",
    "encode",
    "end_tick",
    "make_decoder",
    "packet_edges",
    "packet_waveform",
    "read_samples",
    "read_trace",
    "write_samples",
    "write_trace",
]
