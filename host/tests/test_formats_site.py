"""site.yaml (ringdot.formats.site): parsing, defaults, validation errors naming the file, line and
field, atomic write/read round trip."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from ringdot.errors import FormatError, RingdotError
from ringdot.formats.site import read_site, site_from_dict, write_site
from ringdot.site import Geometry

REPO = Path(__file__).resolve().parents[2]

GOOD = """
protocol: {coding: rupsook, bits: 9, header: long, fps_nominal: 30, symbol_period_s: null}
beacons:
  - {id: 5, position: [1.0, 2.0, 3.04]}
  - id: 6
    position: [4.0, 2.0, 3.04]
    coding: tupsook
    geometry: {dot_diameter: 0.03, ring_inner: 0.07, ring_outer: 0.1, normal: [0, 0, -2]}
    address: 12
passive:
  - {name: hall-lamp, position: [2.5, 5.0, 3.1]}
"""


def write(tmp_path, text, name="site.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_good_site(tmp_path):
    site = read_site(write(tmp_path, GOOD))
    assert site.ids == [5, 6]
    b5, b6 = site.by_id[5], site.by_id[6]
    np.testing.assert_array_equal(b5.position, [1.0, 2.0, 3.04])
    assert b5.coding is None and site.coding_of(5) == "rupsook" and site.coding_of(6) == "tupsook"
    assert b5.geometry == Geometry()
    np.testing.assert_allclose(b6.geometry.normal, [0, 0, -1])  # normalised
    assert b6.geometry.ring_outer == 0.1 and b6.address == 12
    assert site.protocol.bits == 9 and site.protocol.symbol_period_s is None
    assert site.passive[0].name == "hall-lamp"
    np.testing.assert_array_equal(site.positions([6, 5]), [[4.0, 2.0, 3.04], [1.0, 2.0, 3.04]])
    assert site.positions().shape == (2, 3)
    with pytest.raises(RingdotError, match="no beacon with id 7"):
        site.positions([7])


def test_default_geometry_matches_the_board_file():
    board = yaml.safe_load((REPO / "hardware" / "board.yaml").read_text())["led"]
    g = Geometry()
    assert g.dot_diameter == board["dot_diameter"]
    assert g.ring_inner == board["ring_inner_diameter"]
    assert g.ring_outer == board["ring_outer_diameter"]


def test_site_wide_geometry_default_applies_to_every_beacon():
    site = site_from_dict(
        {
            "geometry": {"ring_outer": 0.12},
            "beacons": [
                {"id": 1, "position": [0, 0, 3]},
                {"id": 2, "position": [1, 0, 3], "geometry": {"dot_diameter": 0.01}},
            ],
        }
    )
    assert site.by_id[1].geometry.ring_outer == 0.12
    assert site.by_id[2].geometry.ring_outer == 0.12 and site.by_id[2].geometry.dot_diameter == 0.01


def test_save_and_load_round_trip_is_atomic(tmp_path):
    site = read_site(write(tmp_path, GOOD))
    out = tmp_path / "out.yaml"
    write_site(site, out)
    again = read_site(out)
    assert again.ids == site.ids
    for a, b in zip(site.beacons, again.beacons, strict=True):
        np.testing.assert_array_equal(a.position, b.position)
        assert a.geometry == b.geometry and a.coding == b.coding and a.address == b.address
    assert again.protocol == site.protocol
    assert [p.name for p in again.passive] == ["hall-lamp"]
    assert sorted(os.listdir(tmp_path)) == ["out.yaml", "site.yaml"]  # no temp files left


BAD = [
    ("", None, "empty"),
    ("beacons: 3\n", "beacons", "list"),
    ("beacon: []\n", "beacon", "one of the keys"),
    ("protocol: {}\n", "beacons", "required"),
    ("beacons:\n  - {position: [0, 0, 1]}\n", "beacons[0].id", "required"),
    ("beacons:\n  - {id: -1, position: [0, 0, 1]}\n", "beacons[0].id", "integer"),
    ("beacons:\n  - {id: true, position: [0, 0, 1]}\n", "beacons[0].id", "integer"),
    (
        "beacons:\n  - {id: 1, position: [0, 0, 1]}\n  - {id: 1, position: [1, 0, 1]}\n",
        "beacons[1].id",
        "unique",
    ),
    ("beacons:\n  - {id: 1, position: [0, 0]}\n", "beacons[0].position", "3 numbers"),
    ("beacons:\n  - {id: 1, position: [0, x, 1]}\n", "beacons[0].position[1]", "finite number"),
    ("beacons:\n  - {id: 1, position: [0, .nan, 1]}\n", "beacons[0].position[1]", "finite number"),
    ("beacons:\n  - {id: 1, position: [0, 0, 1], coding: morse}\n", "beacons[0].coding", "rupsook"),
    (
        "beacons:\n  - {id: 1, position: [0, 0, 1], geometry: {ring_outer: -1}}\n",
        "beacons[0].geometry.ring_outer",
        "positive",
    ),
    (
        "beacons:\n  - {id: 1, position: [0, 0, 1], geometry: {ring_inner: 0.09}}\n",
        "beacons[0].geometry.ring_outer",
        "greater",
    ),
    (
        "beacons:\n  - {id: 1, position: [0, 0, 1], geometry: {dot_diameter: 0.07}}\n",
        "beacons[0].geometry.ring_inner",
        "at least",
    ),
    (
        "beacons:\n  - {id: 1, position: [0, 0, 1], geometry: {normal: [0, 0, 0]}}\n",
        "beacons[0].geometry.normal",
        "non-zero",
    ),
    (
        "beacons:\n  - {id: 1, position: [0, 0, 1], geometry: {radius: 1}}\n",
        "beacons[0].geometry.radius",
        "one of the keys",
    ),
    ("beacons:\n  - {id: 1, position: [0, 0, 1], address: 300}\n", "beacons[0].address", "1..247"),
    ("protocol: {bits: 17}\nbeacons: []\n", "protocol.bits", "1..16"),
    ("protocol: {header: medium}\nbeacons: []\n", "protocol.header", "long"),
    ("protocol: {fps_nominal: 0}\nbeacons: []\n", "protocol.fps_nominal", "positive"),
    ("protocol: {symbol_period_s: -1}\nbeacons: []\n", "protocol.symbol_period_s", "positive"),
    (
        "protocol: {bits: 3}\nbeacons:\n  - {id: 8, position: [0, 0, 1]}\n",
        "beacons[0].id",
        r"below 2\^bits",
    ),
    (
        "beacons: []\npassive:\n  - {name: a, position: [0, 0, 1]}\n"
        "  - {name: a, position: [0, 0, 2]}\n",
        "passive[1].name",
        "unique",
    ),
    ("beacons: []\npassive:\n  - {position: [0, 0, 1]}\n", "passive[0].name", "required"),
    ("beacons: [\n", 2, "valid YAML"),
]


@pytest.mark.parametrize("text, field, what", BAD)
def test_errors_name_file_line_field_and_expectation(tmp_path, text, field, what):
    path = write(tmp_path, text)
    with pytest.raises(FormatError, match=what) as info:
        read_site(path)
    err = info.value
    assert str(err).startswith(str(path))
    if field is None or isinstance(field, int):
        assert err.where == field
    else:
        assert isinstance(err.where, int) and 1 <= err.where <= text.count("\n") + 1
        assert str(err).startswith(f"{path}:{err.where}: {field}: expected ")


def test_field_errors_point_at_the_line_of_the_field(tmp_path):
    text = "protocol:\n  bits: 9\nbeacons:\n  - id: 1\n    position:\n      - 0\n      - .inf\n"
    text += "      - 3\n"
    with pytest.raises(FormatError) as info:
        read_site(write(tmp_path, text))
    assert str(info.value) == (
        f"{tmp_path / 'site.yaml'}:7: beacons[0].position[1]: expected a finite number, got inf"
    )
    with pytest.raises(FormatError, match=r":4: beacons\[0\].address: expected an integer"):
        read_site(write(tmp_path, "beacons:\n  - id: 1\n    position: [0, 0, 1]\n    address: x\n"))
