"""ringdot.protocol: the codings of SPEC.md — encoders, exact edges, traces and decoders
(the trace and samples files are read and written by :mod:`ringdot.formats`).

Typical use::

    pkt = encode("rupsook", 37, 9)                      # symbols "LHHHL..."
    ticks, levels = packet_edges(pkt, timing, packets=10)  # exact SPEC §4 edges
    trace = EdgeTrace.from_packet(pkt, timing)           # periodic light of the beacon
    dets = decode_samples("rupsook", 9, samples)         # [Detection(id=37, sample=...), ...]
    get_coding("tupsook").always_visible                 # a coding's traits, by name

Layers (no module imports one above it; host/tests/test_import_cycles.py walks the package):
packet, timing, detection, coding (and the pure SPB math of ringdot.analysis.spb) → the coding
modules (rupsook, tupsook, upsook, ufsook, lookup, service) → registry → program, decoder, edges →
trace.
"""

from ringdot.protocol.coding import Coding
from ringdot.protocol.decoder import decode_samples, make_decoder
from ringdot.protocol.detection import Decoder, Detection, default_confirm
from ringdot.protocol.edges import end_tick, packet_edges, packet_waveform
from ringdot.protocol.packet import LED_KEYS, Packet, Segment
from ringdot.protocol.program import Program, default_timing, encode
from ringdot.protocol.registry import CODINGS, ID_CODINGS, get_coding
from ringdot.protocol.timing import Timing
from ringdot.protocol.trace import EdgeTrace

__all__ = [
    "CODINGS",
    "ID_CODINGS",
    "LED_KEYS",
    "Coding",
    "Decoder",
    "Detection",
    "EdgeTrace",
    "Packet",
    "Program",
    "Segment",
    "Timing",
    "decode_samples",
    "default_confirm",
    "default_timing",
    "encode",
    "end_tick",
    "get_coding",
    "make_decoder",
    "packet_edges",
    "packet_waveform",
]
