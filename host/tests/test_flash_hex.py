"""Intel HEX parsing/validation and the avrdude front end of ``ringdot flash``."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from ringdot.device.app_image import stamp
from ringdot.device.flash import flash_firmware, load_firmware
from ringdot.device.intel_hex import HexImage, check_application, parse_hex
from ringdot.errors import DeviceError, FormatError


def _rec(addr: int, rtype: int, data: bytes) -> str:
    body = bytes([len(data), addr >> 8, addr & 0xFF, rtype]) + data
    return ":" + (body + bytes([(-sum(body)) & 0xFF])).hex().upper()


GOOD = "\n".join([_rec(0, 0, bytes(range(16))), _rec(16, 0, b"\xaa\xbb"), _rec(0, 1, b"")]) + "\n"


def test_parses_data_and_round_trips():
    img = parse_hex(GOOD, "good.hex")
    assert img.size == 18 and img.lowest == 0 and img.end == 18
    assert img.to_bytes()[:16] == bytes(range(16)) and img.to_bytes()[16:] == b"\xaa\xbb"
    again = parse_hex(img.to_hex_text(), "again.hex")
    assert again.memory == img.memory


def test_extended_linear_address_and_gap_fill():
    text = "\n".join([_rec(0, 4, b"\x00\x01"), _rec(0x0010, 0, b"\x01"), _rec(0, 1, b"")])
    img = parse_hex(text)
    assert list(img.memory) == [0x10010]
    assert img.to_bytes()[0x1000F] == 0xFF  # erased flash in the gaps


@pytest.mark.parametrize(
    "text,words",
    [
        (GOOD.replace(":10", ":11", 1), "byte count"),
        (GOOD[:-12] + "\n", "end-of-file"),  # truncated: no EOF record
        (GOOD.replace(":02001000AABB", ":02001000AABC"), "checksum"),
        ("10" + GOOD, "':'"),
        (GOOD.replace(":10000000", ":1000000G"), "hexadecimal"),
        (_rec(0, 6, b"") + "\n" + _rec(0, 1, b""), "record type"),
        (GOOD + _rec(0, 0, b"\x00") + "\n", "follow"),
        (_rec(0, 0, b"\x01") + "\n" + _rec(0, 0, b"\x02") + "\n" + _rec(0, 1, b""), "twice"),
        (_rec(0, 1, b""), "no data"),
    ],
)
def test_malformed_files_are_refused_with_the_line(text, words):
    with pytest.raises(FormatError) as exc:
        parse_hex(text, "fw.hex")
    assert words in str(exc.value) and "fw.hex" in str(exc.value)


def test_application_must_fit_below_the_bootloader():
    img = parse_hex("\n".join([_rec(0, 0, b"\x0c"), _rec(0x7E00, 0, b"\x01"), _rec(0, 1, b"")]))
    with pytest.raises(FormatError, match="above the bootloader"):
        check_application(img, 0x7E00)
    img2 = HexImage("x.hex", {0x100: 1})
    with pytest.raises(FormatError, match="start at address 0"):
        check_application(img2, 0x7E00)
    check_application(parse_hex(GOOD), 0x7E00)


def _fake_avrdude(tmp_path: Path, output: str, status: int) -> str:
    """A stand-in avrdude printing ``output`` and exiting with ``status``; it records its argv."""
    script = tmp_path / "avrdude"
    record = str(tmp_path / "argv")
    script.write_text(
        f"#!{sys.executable}\nimport sys\n"
        f"open({record!r}, 'w').write(' '.join(sys.argv))\n"
        f"sys.stderr.write({output!r})\nsys.exit({status})\n"
    )
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return str(script)


OK_RUN = (
    "avrdude: device signature = 0x1e950f (probably m328p)\n"
    "Writing | ################################################## | 100% 2.18s\n"
    "avrdude: 18 bytes of flash written\n"
    "Reading | ################################################## | 100% 2.31s\n"
    "avrdude: 18 bytes of flash verified\n"
)


@pytest.fixture
def hexfile(tmp_path):
    """GOOD with its image trailer: an image the bootloader would start."""
    p = tmp_path / "fw.hex"
    p.write_text(stamp(parse_hex(GOOD, str(p)), 0x0001).to_hex_text())
    return p


@pytest.fixture
def port(tmp_path):
    p = tmp_path / "ttyFAKE"
    p.write_text("")
    return str(p)


def test_successful_run_reports_progress_and_passes_the_checked_copy(tmp_path, hexfile, port):
    seen: list[tuple[str, int]] = []
    res = flash_firmware(
        port,
        hexfile,
        avrdude=_fake_avrdude(tmp_path, OK_RUN, 0),
        on_progress=lambda ph, pc: seen.append((ph, pc)),
    )
    assert res.verified and res.signature == "0x1e950f" and res.bytes_written == 18
    assert ("write", 100) in seen and ("verify", 100) in seen
    argv = (tmp_path / "argv").read_text()
    assert "-c arduino -p m328p" in argv and f"-P {port} -b 115200" in argv
    assert str(hexfile) not in argv  # avrdude gets the validated copy, not the user's file


@pytest.mark.parametrize(
    "output,words",
    [
        ("avrdude: stk500_getsync() attempt 10 of 10: not in sync: resp=0x00\n", "no sync"),
        ("avrdude: stk500_recv(): programmer is not responding\n", "no sync"),
        (
            "avrdude: device signature = 0x1e9587\navrdude: Expected signature for ATmega328P is "
            "1E 95 0F\n",
            "wrong device signature 0x1e9587",
        ),
        ("avrdude: verification error, first mismatch at byte 0x0042\n", "verify mismatch"),
        (
            'avrdude: ser_open(): can\'t open device "/dev/ttyUSB9": No such file or directory\n',
            "cannot open",
        ),
    ],
)
def test_avrdude_failures_become_one_line_errors(tmp_path, hexfile, port, output, words):
    with pytest.raises(DeviceError) as exc:
        flash_firmware(port, hexfile, avrdude=_fake_avrdude(tmp_path, output, 1))
    assert words in str(exc.value)
    assert "\n" not in str(exc.value)


def test_missing_avrdude_and_bad_file_fail_before_running_anything(tmp_path, hexfile, port):
    with pytest.raises(DeviceError, match="avrdude not found"):
        flash_firmware(port, hexfile, avrdude=str(tmp_path / "nope"))
    bad = tmp_path / "bad.hex"
    bad.write_text(GOOD.replace(":02001000AABB", ":02001000AABC"))
    fake = _fake_avrdude(tmp_path, OK_RUN, 0)
    with pytest.raises(FormatError, match="checksum"):
        flash_firmware(port, bad, avrdude=fake)
    assert not (tmp_path / "argv").exists()  # avrdude never ran


def test_cli_exit_2_with_one_line(tmp_path, hexfile):
    bad = tmp_path / "bad.hex"
    bad.write_text(GOOD[:-12])
    env = dict(os.environ)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ringdot.cli.main",
            "flash",
            "--port",
            "/dev/null",
            "--firmware",
            str(bad),
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "end-of-file" in r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ringdot.cli.main",
            "flash",
            "--port",
            "/dev/null",
            "--firmware",
            str(hexfile),
            "--check-only",
            "--json",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and '"valid":true' in r.stdout


def test_load_firmware_uses_the_board_limit(tmp_path):
    big = tmp_path / "big.hex"
    big.write_text(
        "\n".join(
            [
                _rec(0, 0, b"\x00"),
                _rec(0, 4, b"\x00\x00"),
                _rec(0x7E00, 0, b"\x01"),
                _rec(0, 1, b""),
            ]
        )
    )
    with pytest.raises(FormatError, match="0x07E01"):
        load_firmware(big)
