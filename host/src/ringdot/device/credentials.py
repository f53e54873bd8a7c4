"""Beacon credentials on the host: SipHash-2-4, per-beacon keys and challenge responses (SPEC §8.7).

The site key (16 bytes) stays on the host. Each beacon holds only its own key, derived from the site
key and its serial (:func:`beacon_key`), so a beacon taken from the site reveals nothing about the
others. A beacon without a key accepts the public factory key: its serial twice. A request that
needs the key carries ``tag(key, op, serial, nonce, args)``; the nonce comes from the beacon's FC 65
SCAN answer and is used up by the request, so a recorded request cannot be replayed.

The site key is read from ``--site-key-file`` or the environment variable ``RINGDOT_SITE_KEY`` (32
hex digits), never from the command line (it would end up in the shell history).
"""

from __future__ import annotations

import os
import secrets

from ringdot.errors import RingdotError

SITE_KEY_ENV = "RINGDOT_SITE_KEY"
KEY_BYTES = 16
SERIAL_BYTES = 8
_MASK = (1 << 64) - 1


def _rotl(x: int, b: int) -> int:
    return ((x << b) | (x >> (64 - b))) & _MASK


def _round(v: list[int]) -> None:
    v[0] = (v[0] + v[1]) & _MASK
    v[1] = _rotl(v[1], 13) ^ v[0]
    v[0] = _rotl(v[0], 32)
    v[2] = (v[2] + v[3]) & _MASK
    v[3] = _rotl(v[3], 16) ^ v[2]
    v[0] = (v[0] + v[3]) & _MASK
    v[3] = _rotl(v[3], 21) ^ v[0]
    v[2] = (v[2] + v[1]) & _MASK
    v[1] = _rotl(v[1], 17) ^ v[2]
    v[2] = _rotl(v[2], 32)


def siphash24(key: bytes, msg: bytes) -> int:
    """SipHash-2-4 of ``msg`` under the 16-byte ``key`` (Aumasson & Bernstein 2012), as an int."""
    if len(key) != KEY_BYTES:
        raise RingdotError(f"SipHash key: expected {KEY_BYTES} bytes, got {len(key)}")
    k0 = int.from_bytes(key[:8], "little")
    k1 = int.from_bytes(key[8:], "little")
    v = [
        k0 ^ 0x736F6D6570736575,
        k1 ^ 0x646F72616E646F6D,
        k0 ^ 0x6C7967656E657261,
        k1 ^ 0x7465646279746573,
    ]
    tail = len(msg) % 8
    blocks = [int.from_bytes(msg[i : i + 8], "little") for i in range(0, len(msg) - tail, 8)]
    blocks.append(int.from_bytes(msg[len(msg) - tail :], "little") | ((len(msg) & 0xFF) << 56))
    for m in blocks:
        v[3] ^= m
        _round(v)
        _round(v)
        v[0] ^= m
    v[2] ^= 0xFF
    for _ in range(4):
        _round(v)
    return v[0] ^ v[1] ^ v[2] ^ v[3]


def factory_key(serial: bytes) -> bytes:
    """The public key of a beacon that has no key of its own: its serial twice."""
    return bytes(serial) * 2


def beacon_key(site_key: bytes, serial: bytes) -> bytes:
    """The key one beacon stores: two SipHash blocks of its serial under the site key."""
    label = b"ringdot beacon key"
    return b"".join(
        siphash24(site_key, label + bytes([i]) + bytes(serial)).to_bytes(8, "little")
        for i in range(2)
    )


def tag(key: bytes, op: int, serial: bytes, nonce: bytes, args: bytes = b"") -> bytes:
    """The 8-byte response a beacon checks: MAC of op || serial || nonce || args."""
    return siphash24(key, bytes([op]) + bytes(serial) + bytes(nonce) + bytes(args)).to_bytes(
        8, "little"
    )


def encrypt_key(current: bytes, serial: bytes, nonce: bytes, new_key: bytes) -> bytes:
    """``new_key`` XOR the key stream of (current key, nonce), as SET_KEY sends it."""
    stream = b"".join(tag(current, ord("K"), serial, nonce, bytes([i])) for i in range(2))
    return bytes(a ^ b for a, b in zip(new_key, stream, strict=True))


def parse_site_key(text: str, source: str) -> bytes:
    """32 hex digits (spaces and a trailing newline allowed) -> 16 bytes."""
    digits = "".join(text.split())
    try:
        key = bytes.fromhex(digits)
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise RingdotError(f"{source}: expected a site key of 32 hex digits")
    return key


def load_site_key(path: str | None) -> bytes | None:
    """The site key from ``path`` (``--site-key-file``), else ``$RINGDOT_SITE_KEY``, else None."""
    if path:
        try:
            with open(path, encoding="ascii") as fh:
                return parse_site_key(fh.read(), path)
        except (OSError, UnicodeDecodeError) as exc:
            raise RingdotError(f"{path}: cannot read the site key ({exc})") from None
    text = os.environ.get(SITE_KEY_ENV)
    return parse_site_key(text, SITE_KEY_ENV) if text else None


def new_site_key() -> bytes:
    """A fresh random site key."""
    return secrets.token_bytes(KEY_BYTES)
