"""hardware/board.yaml -> firmware/port/gen/board.h: validation and freshness."""

from __future__ import annotations

import copy

import pytest
import yaml
from ringdot.codegen import repo_root
from ringdot.codegen.board import SOURCE, TARGET, load_board, outputs, parse_board, render_header
from ringdot.errors import FormatError

ROOT = repo_root()
DATA = yaml.safe_load((ROOT / SOURCE).read_text())


def test_generated_header_is_up_to_date():
    [(path, text)] = outputs(ROOT)
    assert path == ROOT / TARGET
    assert path.read_text() == text, "run: python -m ringdot.codegen"


def test_board_facts():
    b = load_board(ROOT)
    assert b.clock_hz == 16_000_000 and b.part == "atmega328p"
    assert (b.pins["ring"].name, b.pins["dot"].name) == ("PB1", "PB2")
    assert b.app_flash_limit == 32768 - 512
    text = render_header(b)
    assert "#define RD_PIN_RING_PORT PORTB" in text and "#define RD_PIN_RING_BIT 1" in text
    assert "#define RD_BOARD_APP_FLASH_LIMIT 32256UL" in text
    assert (
        f"#define RD_LED_RING_OUTER_DIAMETER_UM {round(b.led['ring_outer_diameter'] * 1e6)}UL"
        in text
    )
    # the driver's slower edge sets the extra unsafe width
    on, off = b.edge_delay_s()
    assert 0 < on < b.unsafe_width_s() and 0 < off < b.unsafe_width_s()


def _broken(path: list[str], value):
    d = copy.deepcopy(DATA)
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path,value,words",
    [
        (["pins", "ring", "pin"], "PB3", "OC1A"),
        (["pins", "dot", "pin"], "PX2", "pin like PB1"),
        (["pins", "rs485_de", "pin"], "PB5", "share a pin"),
        (["mcu", "clock_hz"], 100, "clock_hz"),
        (["led", "ring_inner_diameter"], 0.01, "dot_diameter < ring_inner_diameter"),
        (["driver", "rise_time_s"], -1e-9, "positive"),
        (["driver", "fall_time_s"], KeyError, "missing field 'fall_time_s'"),
        (["uart", "bauds"], [], "baud rates"),
    ],
)
def test_bad_board_file_names_the_field(path, value, words):
    with pytest.raises(FormatError) as exc:
        parse_board(_broken(path, value))
    assert words in str(exc.value) and SOURCE in str(exc.value)
