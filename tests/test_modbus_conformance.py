"""Modbus RTU conformance of the beacon over its pty, with raw frames (pyserial), against the native
simulator and the simavr one running the real AVR binary. Expected wire bytes are written out here
(SPEC.md §8), never taken from the firmware."""

from __future__ import annotations

import random
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from ringdot import registers
from ringdot.formats.trace import read_trace
from support.modbus_frames import (
    HR,
    UNLOCK_KEY,
    crc16,
    exception_frame,
    frame,
    hexs,
    read_req,
    u16,
    write_multiple,
    write_single,
)
from support.raw_bus import RawBus
from support.simulators import Simulator, run_simulator

KINDS = ["beacon-sim", "beacon-avrsim"]


@pytest.fixture(scope="module", params=KINDS)
def bus(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[RawBus]:
    """One simulator per kind for the whole module."""
    eeprom = tmp_path_factory.mktemp(request.param) / "eeprom.bin"
    with Simulator(request.param, eeprom=eeprom) as sim, sim.open_bus() as bus:
        yield bus


def test_read_defaults_exact_bytes(bus: RawBus) -> None:
    r = bus.transact(read_req(1, 3, HR["beacon_id"], 3))
    d = registers.HOLDING
    body = bytes([1, 3, 6]) + u16(d["beacon_id"].default) + u16(d["id_bits"].default)
    assert r == frame(body + u16(d["coding"].default))
    assert bus.read_ir("fw_version") == registers.FW_VERSION
    assert bus.read_ir("config_layout_version") == registers.LAYOUT_VERSION
    assert bus.read_hr("symbol_period") == d["symbol_period"].default


def test_bad_crc_is_ignored(bus: RawBus) -> None:
    before = bus.read_ir("bus_comm_error_count")
    good = read_req(1, 3, 0, 1)
    bad = good[:-1] + bytes([good[-1] ^ 0x01])
    assert bus.expect_silence(bad) == b""
    assert bus.read_ir("bus_comm_error_count") == before + 1


def test_other_address_is_ignored(bus: RawBus) -> None:
    assert bus.expect_silence(read_req(7, 3, 0, 1)) == b""


def test_unknown_function_is_exception_01(bus: RawBus) -> None:
    for fc in (0x07, 0x41, 0x01):  # FC 01 (coils) is not implemented either
        assert bus.transact(frame(1, fc, u16(0), u16(1))) == exception_frame(1, fc, 1)


def test_address_outside_the_map_is_exception_02(bus: RawBus) -> None:
    end_cfg = registers.CONFIG_WORDS
    assert bus.transact(read_req(1, 3, end_cfg, 1)) == exception_frame(1, 3, 2)
    assert bus.transact(read_req(1, 3, end_cfg - 1, 2)) == exception_frame(1, 3, 2)  # partly
    assert bus.transact(read_req(1, 3, 0x9000, 1)) == exception_frame(1, 3, 2)
    last_in = max(r.address + r.count for r in registers.INPUT.values())
    assert bus.transact(read_req(1, 4, last_in, 1)) == exception_frame(1, 4, 2)
    assert bus.transact(read_req(1, 4, last_in - 1, 2)) == exception_frame(1, 4, 2)
    assert bus.transact(write_single(1, 0x0050, 1)) == exception_frame(1, 6, 2)
    assert bus.transact(write_multiple(1, end_cfg - 1, [1, 2])) == exception_frame(1, 16, 2)
    # half of the 3-register symbol_period
    assert bus.transact(write_single(1, HR["symbol_period"] + 2, 0)) == exception_frame(1, 6, 2)


def test_bad_quantity_or_byte_count_is_exception_03(bus: RawBus) -> None:
    for qty in (0, 126):
        assert bus.transact(read_req(1, 3, 0, qty)) == exception_frame(1, 3, 3)
        assert bus.transact(read_req(1, 4, 0, qty)) == exception_frame(1, 4, 3)
    # quantity is checked before the address (libmodbus order)
    assert bus.transact(read_req(1, 3, 0xFFF0, 0)) == exception_frame(1, 3, 3)
    # FC 16: quantity 0, quantity 124 (> 123), byte count != 2 * quantity, data shorter than said
    assert bus.transact(frame(1, 16, u16(0), u16(0), 0)) == exception_frame(1, 16, 3)
    assert bus.transact(frame(1, 16, u16(0), u16(124), 248, u16(1))) == exception_frame(1, 16, 3)
    assert bus.transact(frame(1, 16, u16(0), u16(1), 4, u16(5), u16(6))) == exception_frame(
        1, 16, 3
    )
    assert bus.transact(frame(1, 16, u16(0), u16(2), 4, u16(5))) == exception_frame(1, 16, 3)


def test_locked_commissioning_write_is_exception_01_and_changes_nothing(
    bus: RawBus,
) -> None:
    bus.transact(write_single(1, HR["unlock"], 0))  # make sure it is locked
    before = bus.read_hr("beacon_id")
    assert bus.transact(write_single(1, HR["beacon_id"], 321)) == exception_frame(1, 6, 1)
    assert bus.transact(write_multiple(1, HR["beacon_id"], [321, 9])) == exception_frame(1, 16, 1)
    assert bus.transact(write_single(1, HR["command"], 1)) == exception_frame(1, 6, 1)
    assert bus.read_hr("beacon_id") == before
    assert bus.read_ir("last_error") == registers.ENUMS["error"]["locked"]
    # wrong key: 03, still locked
    assert bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY ^ 1)) == exception_frame(1, 6, 3)
    assert bus.read_hr("unlock") == 0


def test_out_of_range_write_is_exception_03_and_stages_nothing(bus: RawBus) -> None:
    req = write_single(1, HR["unlock"], UNLOCK_KEY)
    assert bus.transact(req) == req  # FC 06 response echoes the request
    good = bus.read_hr("beacon_id")
    # beacon_id ok, id_bits 17 out of range: the whole FC 16 is refused
    assert bus.transact(write_multiple(1, HR["beacon_id"], [good + 1, 17])) == exception_frame(
        1, 16, 3
    )
    assert bus.read_hr("beacon_id") == good
    assert bus.transact(write_single(1, HR["baud"], 193)) == exception_frame(1, 6, 3)
    assert bus.transact(write_single(1, HR["coding"], 8)) == exception_frame(1, 6, 3)
    assert bus.read_ir("last_error") == registers.ENUMS["error"]["range"]
    bus.transact(write_single(1, HR["unlock"], 0))


def test_broadcast_is_never_acted_on(bus: RawBus) -> None:
    """Broadcasts (address 0) are neither answered nor acted on (SPEC §8.9): the issue's one-frame
    site reset (factory unlock value + factory_reset in one FC 16), an unlock, config writes, an
    identify. The beacon keeps its address, ID and coding."""
    before = {n: bus.read_hr(n) for n in ("beacon_id", "coding", "modbus_address")}
    attack = bytes.fromhex("0010010000020452440004")
    c = crc16(attack)
    assert bus.expect_silence(attack + bytes([c & 0xFF, c >> 8])) == b""
    assert bus.expect_silence(write_single(0, HR["unlock"], UNLOCK_KEY)) == b""
    assert bus.expect_silence(write_single(0, HR["beacon_id"], before["beacon_id"] + 5)) == b""
    assert bus.expect_silence(write_multiple(0, HR["identify_seconds"], [60])) == b""
    assert bus.expect_silence(write_single(0, HR["command"], registers.COMMANDS["identify"])) == b""
    assert bus.read_ir("identify_remaining") == 0
    assert bus.read_hr("unlock") == 0
    assert {n: bus.read_hr(n) for n in before} == before
    assert bus.read_hr("identify_seconds") != 60
    # a broadcast read does nothing and is not answered either
    assert bus.expect_silence(read_req(0, 3, 0, 1)) == b""


def test_intra_frame_gap_discards_the_frame(bus: RawBus) -> None:
    """A valid request split by a silence longer than t1.5 (0.86 ms at 19200 Bd) is not answered:
    below t3.5 it is one frame with a gap (frame_gap_count), above it two broken fragments
    (bus_comm_error_count). The exact t1.5/t3.5 boundaries are tested in modbus_rtu_test.c."""
    req = read_req(1, 3, 0, 1)
    assert bus.transact(req)[:3] == bytes([1, 3, 2])  # control: in one piece it is answered
    for split, pause in ((1, 0.005), (3, 0.01), (6, 0.05)):
        before = bus.read_ir("frame_gap_count") + bus.read_ir("bus_comm_error_count")
        bus.drain()
        bus.send(req[:split])
        time.sleep(pause)
        bus.send(req[split:])
        assert bus.collect(timeout=0.4, quiet=0.05) == b""
        after = bus.read_ir("frame_gap_count") + bus.read_ir("bus_comm_error_count")
        assert after > before
    assert bus.transact(req)[:3] == bytes([1, 3, 2])


def test_diagnostics_and_identification(bus: RawBus) -> None:
    echo = frame(1, 8, u16(0), b"\x12\x34\x56")
    assert bus.transact(echo) == echo
    r = bus.transact(frame(1, 0x11))
    text = b"ringdot beacon %d.%d" % (
        registers.FW_VERSION_MAJOR,
        registers.FW_VERSION_MINOR,
    )
    assert r == frame(1, 0x11, 2 + len(text), 0x52, 0xFF, text)
    r = bus.transact(frame(1, 0x2B, 0x0E, 0x01, 0x00))
    ver = b"%d.%d" % (registers.FW_VERSION_MAJOR, registers.FW_VERSION_MINOR)
    objs = bytes([0, 7]) + b"ringdot" + bytes([1, 6]) + b"beacon" + bytes([2, len(ver)]) + ver
    assert r == frame(1, 0x2B, 0x0E, 0x01, 0x83, 0x00, 0x00, 3, objs)
    # read code 03 (extended) is answered at the beacon's level, regular: all 5 objects (§6.21)
    r = bus.transact(frame(1, 0x2B, 0x0E, 0x03, 0x00))
    assert r[:8] == bytes([1, 0x2B, 0x0E, 0x03, 0x83, 0x00, 0x00, 5]) and crc16(r) == 0
    # counters: 0x0B bus message count equals the input register (read after, +1 for the read)
    r = bus.transact(frame(1, 8, u16(0x0B), u16(0)))
    assert r[:4] == bytes([1, 8, 0, 0x0B]) and crc16(r) == 0
    assert bus.read_ir("bus_message_count") == int.from_bytes(r[4:6], "big") + 1


def test_listen_only_and_restart(bus: RawBus) -> None:
    assert bus.expect_silence(frame(1, 8, u16(0x04), u16(0))) == b""
    assert bus.expect_silence(read_req(1, 3, 0, 1)) == b""
    assert bus.expect_silence(frame(1, 8, u16(0x01), u16(0))) == b""  # restart: silent here
    r = bus.transact(read_req(1, 3, 0, 1))
    assert r[:3] == bytes([1, 3, 2])
    # the restart cleared the counters: 1 message before this read (the read itself)
    assert bus.read_ir("bus_message_count") == 2


def random_frames(rng: random.Random, n: int) -> Iterator[bytes]:
    """Random frames for other servers (2..247), half with a valid CRC; mostly short (the bus is
    slow), one in fifty longer than 256 bytes."""
    for _ in range(n):
        size = rng.randint(257, 262) if rng.random() < 0.02 else rng.randint(1, 12)
        body = bytes([rng.randint(2, 247)]) + rng.randbytes(size - 1)
        if 4 <= size <= 256 and rng.random() < 0.5:
            c = crc16(body[:-2])
            body = body[:-2] + bytes([c & 0xFF, c >> 8])
        yield body


def test_random_frames_no_hang_counters_consistent(bus: RawBus) -> None:
    """200 random frames over the pty, paced by wall-clock pauses. How the simulated bus splits
    them depends on the simulator's speed, so the exact per-frame accounting is in
    modbus_rtu_test.c (10^4 frames) and the 10^4-frame bus run is the bus-script test below; here:
    nothing is ever answered, every frame the server saw was classified once, none reached this
    server, and it still answers."""
    n = 200
    rng = random.Random(1234)
    names = (
        "bus_message_count",
        "bus_comm_error_count",
        "bus_char_overrun_count",
        "frame_gap_count",
        "server_message_count",
        "bus_exception_count",
    )
    before = {k: bus.read_ir(k) for k in names}
    replies = b""
    for i, f in enumerate(random_frames(rng, n)):
        bus.send(f)
        # the frame's time on the wire, then more than t3.5 of silence
        time.sleep(len(f) * 11 / 19200 + 0.003)
        if i % 50 == 49:
            replies += bus.drain()
    replies += bus.collect(timeout=1.0, quiet=0.2)
    assert replies == b""
    # the next valid request is answered (after the simulated bus has caught up)
    polls = bus.wait_answering(timeout=60)
    after = {k: bus.read_ir(k) for k in names}
    d = {k: (after[k] - before[k]) % 65536 for k in names}
    own = polls + len(names)  # requests of ours since `before` (at most)
    assert len(names) <= d["server_message_count"] <= own  # no random frame reached this server
    seen = d["bus_message_count"] - d["server_message_count"] + d["bus_comm_error_count"]
    seen += d["bus_char_overrun_count"] + d["frame_gap_count"]
    assert 0 < seen <= n + own  # each frame the server saw is classified once
    assert d["bus_exception_count"] == 0
    assert bus.transact(read_req(1, 3, 0, 1))[:3] == bytes([1, 3, 2])


def test_ten_thousand_random_frames_then_commissioning(tmp_path: Path) -> None:
    """beacon-sim --bus-script (virtual time, as fast as possible): 10^4 random frames, some for
    this server, with t3.5 of silence after each, and every 100 frames a valid marker write; then
    unlock, a new ID (321) and save. The saved EEPROM boots with that ID and the last marker: the
    server neither hung nor lost requests in or after the noise."""
    rng = random.Random(99)
    t_char = 11 / 19200
    t = 0.1
    unlock = write_single(1, HR["unlock"], UNLOCK_KEY)
    lines = ["0.05 " + " ".join(f"{b:02x}" for b in unlock)]
    for i in range(10_000):
        if i % 100 == 99:  # a marker write every 100 frames: fps_nominal = 100 + i
            marker = write_single(1, HR["fps_nominal"], 100 + i)
            lines.append(f"{t:.6f} " + " ".join(f"{b:02x}" for b in marker))
            t += len(marker) * t_char + 0.004
        size = rng.randint(257, 258) if rng.random() < 0.02 else rng.randint(1, 16)
        body = bytearray(rng.randbytes(size))
        body[0] = rng.choice([0, 1, rng.randint(2, 247)])
        if body[0] in (0, 1) and size >= 4:
            body[1] = rng.choice([3, 4, 8, 0x11, 0x2B, 0x41])  # read-like functions only
        if 4 <= size <= 256 and rng.random() < 0.5:
            c = crc16(bytes(body[:-2]))
            body[-2:] = bytes([c & 0xFF, c >> 8])
        lines.append(f"{t:.6f} " + " ".join(f"{b:02x}" for b in body) + f"  # {i}")
        t += size * t_char + 0.004
    for f in (  # still the session of the first unlock: its staged markers are saved too
        frame(1, 8, u16(0x01), u16(0)),  # leave listen-only mode, if the noise set it
        write_single(1, HR["beacon_id"], 321),
        write_single(1, HR["command"], registers.COMMANDS["save"]),
    ):
        lines.append(f"{t:.6f} {hexs(f)}")
        t += 0.05
    header = run_bus_script_then_boot(tmp_path, lines, t + 0.1)
    assert header["id"] == "321"
    assert header["fps_nominal"] == "100.99"  # the last marker (10099 centi-fps) was processed


def run_bus_script_then_boot(tmp_path: Path, lines: list[str], duration: float) -> dict[str, str]:
    """Play ``lines`` (a --bus-script) into beacon-sim on a fresh EEPROM, then boot it again from that
    EEPROM and return the new trace's header: what the first run saved."""
    script, eeprom, trace = tmp_path / "frames.bus", tmp_path / "e.eep", tmp_path / "boot.trace"
    script.write_text("\n".join(lines) + "\n")
    for args in (
        ["--bus-script", str(script), "--duration", f"{duration}"],
        ["--trace", str(trace), "--duration", "0.01"],
    ):
        run_simulator("beacon-sim", "--eeprom", str(eeprom), *args)
    return read_trace(trace).header


def test_intra_frame_gap_exact_timing_on_the_virtual_bus(tmp_path: Path) -> None:
    """beacon-sim --bus-script puts bytes on the bus at exact virtual times, so the t1.5 rule is
    tested end to end: writes split by a silence of 0.5 ms (< t1.5 = 0.86 ms at 19200 Bd) are
    applied, those split by 1.2 ms or 1.9 ms (between t1.5 and t3.5 = 2.0 ms) are discarded; a save
    at the end makes the outcome visible in the next boot's trace header."""
    t_char = 11 / 19200

    lines = [f"0.05 {hexs(write_single(1, HR['unlock'], UNLOCK_KEY))}"]
    cases = [  # (register, value, silence in s)
        ("fps_nominal", 2222, 0.0005),
        ("beacon_id", 77, 0.0012),
        ("hf_half_period", 500, 0.0019),
        ("carrier_n", 9, 0.0002),
    ]
    t = 0.1
    for name, value, gap in cases:
        f = write_single(1, HR[name], value)
        lines.append(f"{t:.7f} {hexs(f[:3])}")
        lines.append(f"{t + 3 * t_char + gap:.7f} {hexs(f[3:])}")
        t += 0.1
    lines.append(f"{t:.3f} {hexs(write_single(1, HR['command'], registers.COMMANDS['save']))}")
    header = run_bus_script_then_boot(tmp_path, lines, t + 0.2)
    assert header["fps_nominal"] == "22.22"  # 0.5 ms: applied
    assert header["id"] == str(registers.HOLDING["beacon_id"].default)  # 1.2 ms: discarded
    assert header["hf_half_period"] == "400"  # 1.9 ms: discarded
    assert header["carrier_n"] == "9"  # 0.2 ms: applied


def test_reply_waits_t35_on_the_real_binary(tmp_path: Path) -> None:
    """The real AVR binary (beacon-avrsim --bus-log) starts every reply at least t3.5 (2.005 ms at
    19200 Bd) after the last byte of the request (the end-of-frame detection), and soon after it."""
    log = tmp_path / "bus.log"
    with (
        Simulator("beacon-avrsim", eeprom=tmp_path / "e.eep", bus_log=log) as sim,
        sim.open_bus() as bus,
    ):
        for start in range(5):
            assert bus.transact(read_req(1, 3, start, 2))[:3] == bytes([1, 3, 4])
    events = []  # (t_ns, kind, start_ns)
    for line in log.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[1] == "rx":
            events.append((int(parts[0]), "rx", int(parts[0])))
        elif len(parts) >= 5 and parts[1] == "tx":
            events.append((int(parts[3]), "tx", int(parts[3])))
    events.sort()
    t_char_ns = 11 / 19200 * 1e9
    silences = []
    last_rx = None
    for t, kind, _ in events:
        if kind == "rx":
            last_rx = t
        elif last_rx is not None:  # first byte of a reply after a request
            # the log gives a received byte's start bit; its stop bit ends one character later
            silences.append(t - (last_rx + t_char_ns))
            last_rx = None
    assert len(silences) >= 5
    t35_ns = 3.5 * t_char_ns
    assert min(silences) >= t35_ns, silences
    assert max(silences) < 20e6, silences  # and the reply follows within 20 ms
