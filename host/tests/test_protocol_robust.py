"""Decoders under mild noise and camera frequency error: most packets decode, none decodes wrong."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol import decode_samples
from test_protocol_roundtrip import simulate  # same directory (pytest rootdir import)

CODINGS = ["rupsook", "tupsook", "upsook", "ufsook", "lookup"]


@pytest.mark.parametrize("coding", CODINGS)
@pytest.mark.parametrize("noise, fps_error", [(3.0, 0.0), (2.0, 0.003), (0.0, -0.02)])
def test_noise_and_frequency_error(coding, noise, fps_error):
    bits, bid, receptions = 9, 0b101100101, 30
    rng = np.random.default_rng(5)
    x = simulate(
        coding, bid, bits, receptions=receptions, noise_sigma=noise, fps_error_hz=fps_error, rng=rng
    )
    ids = [d.id for d in decode_samples(coding, bits, x)]
    assert all(i == bid for i in ids), ids
    assert len(ids) >= (0.3 if fps_error < -0.01 else 0.6) * receptions
