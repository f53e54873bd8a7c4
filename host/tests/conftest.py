"""Fixtures of the host unit tests.

``fake_beacon(addresses=(1,))`` starts an in-process Modbus beacon on a pty (beacon_fake.FakeBeacon)
and closes it after the test; the system tests in tests/ run the real simulators instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from beacon_fake import FakeBeacon


@pytest.fixture
def fake_beacon() -> Iterator[Callable[..., FakeBeacon]]:
    started: list[FakeBeacon] = []

    def start(addresses: tuple[int, ...] = (1,)) -> FakeBeacon:
        fake = FakeBeacon(addresses)
        started.append(fake)
        return fake

    yield start
    for fake in started:
        fake.close()
