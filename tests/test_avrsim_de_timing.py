"""RS-485 driver enable on the real binary: asserted before the first start bit of a reply and
released only after the last stop bit has left the shift register, at every supported baud.

The harness logs the DE pin (PD2) and, for every transmitted byte, when its start bit begins and
its last stop bit ends on the wire (from the USART0 configuration the firmware wrote).
"""

from __future__ import annotations

from itertools import pairwise

import pytest
import serial
from support.modbus_frames import with_crc
from support.simulators import Simulator, make_eeprom
from support.traces import read_bus_log

REQUEST = bytes.fromhex("01 04 00 00 00 02 71 CB")  # FC 04, input registers 0..1, address 1
# (baud, parity register value, bits per character: start + 8 data + parity + stop bits)
LINES = [
    (9600, "even", 11),
    (19200, "none", 11),
    (57600, "odd", 11),
    (115200, "even", 11),
]


@pytest.mark.parametrize("baud,parity,char_bits", LINES)
def test_driver_enable_brackets_every_reply(tmp_path, baud, parity, char_bits):
    assert with_crc(REQUEST[:-2]) == REQUEST
    eeprom = make_eeprom(tmp_path / "ee.bin", {"baud": baud, "parity": parity})
    bus = tmp_path / "bus.log"
    with Simulator("beacon-avrsim", eeprom=eeprom, bus_log=bus, duration=20, quiet=True) as sim:
        # a pty carries bytes: the host side's parity setting does not matter (and Linux refuses
        # PARENB on a pty); the simulated USART frames the bytes as the firmware configured it
        with serial.Serial(sim.port, baud, timeout=3) as s:
            s.reset_input_buffer()
            s.write(REQUEST)
            reply = s.read(9)
        assert len(reply) == 9 and reply[:3] == bytes([1, 4, 4]) and with_crc(reply[:-2]) == reply

    events = read_bus_log(bus)
    bit_ns = 1e9 / baud
    tx = [(int(f[1]), int(f[2])) for t, kind, f in events if kind == "tx"]
    de = [(t, int(f[0])) for t, kind, f in events if kind == "de"]
    assert len(tx) >= 9
    # group transmitted bytes into frames (a gap above 3.5 characters separates frames)
    frames, current = [], [tx[0]]
    for prev, cur in pairwise(tx):
        if cur[0] - prev[1] > 3.5 * char_bits * bit_ns:
            frames.append(current)
            current = []
        current.append(cur)
    frames.append(current)
    # Modbus serial line spec: t1.5 is 1.5 characters, fixed at 750 us above 19200 Bd
    t15 = 750_000 if baud > 19200 else 1.5 * char_bits * bit_ns
    for frame in frames:
        first_start, last_end = frame[0][0], frame[-1][1]
        # UBRR rounding makes the real rate up to 2.1 % fast (117647 Bd for 115200)
        assert last_end - first_start >= len(frame) * char_bits * bit_ns * 0.978
        # inside a frame the characters follow each other without a gap of t1.5 (the TX
        # interrupt can wait behind an LED compare interrupt at a packet boundary)
        for a, b in pairwise(frame):
            assert b[0] - a[1] < t15
        rises = [t for t, v in de if v == 1 and t <= first_start]
        assert rises, "DE not asserted before the first start bit"
        rise = rises[-1]
        falls = [t for t, v in de if v == 0 and t > rise]
        assert falls, "DE never released"
        fall = falls[0]
        assert fall >= last_end, "DE released before the last stop bit left"
        # released well before the bus may be driven by anyone else: within t1.5 (1.5 characters,
        # 750 us above 19200 Bd), so a master that keeps the required t3.5 silence never meets a
        # driving beacon (the release waits for the transmit-complete interrupt, which the LED
        # compare interrupts can delay by up to ~1500 cycles)
        assert fall - last_end < t15
        assert first_start - rise < 100_000  # and asserted just before sending
