"""Closed-loop SPB calibration against beacon-sim in real time.

The beacon is designed for a 30 fps camera; the simulated camera runs at 29.97 fps and watches the
edge trace the simulator writes as it runs (``--sim-camera trace=FILE``), through the shared camera
model. The loop must end within tolerance, restore the coding and save; after a restart the saved
symbol period gives the target SPB for that camera (checked from the timing, independently of the
estimators).
"""

from __future__ import annotations

import json

from ringdot import registers as regmap
from ringdot import sampling
from ringdot.analysis import spb
from ringdot.device.modbus_client import BeaconClient
from ringdot.protocol.decoder import decode_samples
from ringdot.protocol.rupsook import packet_length
from ringdot.sim.spb_camera import program_trace
from support.cli import ringdot
from support.simulators import Simulator


def test_calibrate_realtime_trace_camera_2997_fps(tmp_path):
    trace = tmp_path / "beacon.trace"
    target, tol, cam_fps = 3.6, 0.02, 29.97
    with Simulator("beacon-sim", eeprom=tmp_path / "cal.eep", trace=trace) as sim:
        with BeaconClient(sim.port) as c:
            before = c.read_many_raw(["coding", "symbol_period", "id_bits", "header"])
        m = packet_length(before["id_bits"], "long" if before["header"] == 0 else "short")
        t_b = before["symbol_period"] / 65536.0 / regmap.CLOCK_HZ
        assert (
            abs(spb.expected_protocol_spb(1 / cam_fps, t_b, m) - target) > tol
        )  # off before calibration

        res = ringdot(
            "spb", "calibrate", "--port", sim.port, "--address", "1",
            "--sim-camera", f"fps={cam_fps},noise=2,trace={trace}",
            "--target", str(target), "--tolerance", str(tol), "--max-steps", "4", "--json",
            timeout=180,
        )  # fmt: skip
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        assert doc["converged"] and doc["saved"] and len(doc["steps"]) <= 3
        last = doc["steps"][-1]
        assert abs(last["spb_protocol"] - target) + last["uncertainty"] <= tol

        sim.restart()
        with BeaconClient(sim.port) as c:
            after = c.read_many_raw(["coding", "symbol_period"])
            names = [
                "coding",
                "beacon_id",
                "id_bits",
                "header",
                "led_keys",
                "symbol_period",
            ]
            config = {n: c.read(n) for n in names + ["carrier_n", "hf_half_period"]}
        assert after["coding"] == before["coding"]  # coding restored
        assert after["symbol_period"] == doc["final_symbol_period"]
        t_b = after["symbol_period"] / 65536.0 / regmap.CLOCK_HZ
        assert abs(spb.expected_protocol_spb(1 / cam_fps, t_b, m) - target) <= tol

        # the saved program, seen by the 29.97 fps camera, decodes to the beacon's ID
        trace = program_trace(config, regmap.CLOCK_HZ)
        x, _ = sampling.sample(
            trace, 400, cam_fps, exposure_s=100e-6, start_s=0.37, low=40, high=160,
            weights=(7.0, 1.0), noise_sigma=2.0, rng=1,
        )  # fmt: skip
        header = str(config["header"])
        ids = {d.id for d in decode_samples("rupsook", int(config["id_bits"]), x, header=header)}
        assert ids == {int(config["beacon_id"])}
