"""Host side of the beacon credentials (SPEC §8.7): SipHash-2-4 against the reference vectors and
the firmware's own tag, key derivation, site key files."""

from __future__ import annotations

import pytest
from ringdot.device import credentials as cr
from ringdot.device.modbus_rtu import frame
from ringdot.device.serial_ops import Answer, _split
from ringdot.errors import RingdotError

KEY = bytes(range(16))


def test_siphash_reference_vectors():
    # SipHash paper, appendix A (key 00..0f, message 00..n-1), as little-endian 64-bit numbers
    assert cr.siphash24(KEY, b"") == 0x726FDB47DD0E0E31
    assert cr.siphash24(KEY, bytes(range(15))) == 0xA129CA6149BE45E5
    assert cr.siphash24(KEY, bytes(range(63))) == 0x958A324CEB064572


def test_tag_matches_the_firmware():
    # firmware/tests/modbus_security_test.c prints the same tag for this serial and nonce
    serial = bytes.fromhex("5244000012345678")
    t = cr.tag(cr.factory_key(serial), 2, serial, bytes.fromhex("0000000100000000"))
    assert int.from_bytes(t, "little") == 0xFBC03AD6598940FD


def test_beacon_keys_differ_per_beacon_and_site():
    s1, s2 = bytes.fromhex("5244000000000001"), bytes.fromhex("5244000000000002")
    site = bytes(16)
    k = cr.beacon_key(site, s1)
    assert len(k) == 16
    assert k != cr.beacon_key(site, s2)
    assert k != cr.beacon_key(bytes([1]) + bytes(15), s1)
    assert cr.factory_key(s1) == s1 + s1


def test_key_encryption_round_trips():
    serial, nonce = bytes(range(8)), bytes(range(8, 16))
    new = bytes(range(100, 116))
    enc = cr.encrypt_key(cr.factory_key(serial), serial, nonce, new)
    assert enc != new
    assert cr.encrypt_key(cr.factory_key(serial), serial, nonce, enc) == new


def test_site_key_sources(tmp_path, monkeypatch):
    f = tmp_path / "site.key"
    f.write_text("00112233 44556677 8899aabb ccddeeff\n")
    assert cr.load_site_key(str(f)) == bytes.fromhex("00112233445566778899aabbccddeeff")
    monkeypatch.setenv(cr.SITE_KEY_ENV, "ff" * 16)
    assert cr.load_site_key(None) == b"\xff" * 16
    monkeypatch.delenv(cr.SITE_KEY_ENV)
    assert cr.load_site_key(None) is None
    f.write_text("abc")
    with pytest.raises(RingdotError, match="32 hex digits"):
        cr.load_site_key(str(f))
    with pytest.raises(RingdotError, match="cannot read"):
        cr.load_site_key(str(tmp_path / "missing"))
    assert len(cr.new_site_key()) == 16


def test_answers_are_classified():
    one = frame(1, bytes([0x41, 1]) + bytes(17))
    assert _split(b"", 1) == Answer("none")
    assert _split(one, 1).kind == "one"
    assert _split(one + one, 1).kind == "many"  # two beacons back to back
    assert _split(one[:-1] + b"\x00", 1).kind == "many"  # overlapping: bad CRC
    exc = frame(1, bytes([0xC1, 3]))
    assert _split(exc, 1).exception == 3
