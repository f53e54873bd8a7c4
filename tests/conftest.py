"""Fixtures of the system tests (tests/support holds the code; its docstring lists the API).

- ``start_simulator(kind, **options)``: start beacon-sim or beacon-avrsim (``support.simulators.Simulator``
  options), wait until it answers, stop and reap it after the test. ``beacon_sim(**options)`` and
  ``avr_sim(**options)`` are the same with the kind given.
- A missing firmware build skips locally and fails in CI (``support.builds.require_build``).
- After every test module, a simulator process of this test run that is still alive is an error naming it
  (it is killed first, so it cannot disturb the next module).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from support.simulators import Simulator, leaked_simulators

StartSimulator = Callable[..., Simulator]


@pytest.fixture
def start_simulator() -> Iterator[StartSimulator]:
    started: list[Simulator] = []

    def start(kind: str, **options: object) -> Simulator:
        sim = Simulator(kind, **options)  # type: ignore[arg-type]
        started.append(sim)
        return sim

    yield start
    for sim in started:
        sim.stop()


@pytest.fixture
def beacon_sim(start_simulator: StartSimulator) -> StartSimulator:
    return lambda **options: start_simulator("beacon-sim", **options)


@pytest.fixture
def avr_sim(start_simulator: StartSimulator) -> StartSimulator:
    return lambda **options: start_simulator("beacon-avrsim", **options)


@pytest.fixture(autouse=True, scope="module")
def no_leaked_simulators(request: pytest.FixtureRequest) -> Iterator[None]:
    yield
    leaked = leaked_simulators()
    if leaked:
        pytest.fail(
            f"{request.module.__name__} left simulator processes running (killed now): "
            + "; ".join(leaked),
            pytrace=False,
        )
