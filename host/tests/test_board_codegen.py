"""hardware/board.yaml -> firmware/port/gen/board.h and ringdot.board: validation, freshness, and
the rule that runtime code reads the generated module, never the generator."""

from __future__ import annotations

import copy
import re
import shutil
import sys
from pathlib import Path

import pytest
import ringdot
import yaml
from ringdot import board as generated
from ringdot.codegen import __main__ as codegen_main
from ringdot.codegen import all_outputs, repo_root
from ringdot.codegen.board import (
    PY_TARGET,
    SOURCE,
    TARGET,
    load_board,
    outputs,
    parse_board,
    render_header,
)
from ringdot.errors import FormatError

ROOT = repo_root()
DATA = yaml.safe_load((ROOT / SOURCE).read_text())


def test_generated_header_and_module_are_up_to_date():
    (header, h_text), (module, py_text) = outputs(ROOT)
    assert (header, module) == (ROOT / TARGET, ROOT / PY_TARGET)
    assert header.read_text() == h_text, "run: python -m ringdot.codegen"
    assert module.read_text() == py_text, "run: python -m ringdot.codegen"


def test_generated_module_holds_the_board_facts():
    b = load_board(ROOT)
    assert generated.APP_FLASH_LIMIT == b.app_flash_limit == 32768 - 2048 - 16
    assert generated.BOOT_START == b.boot_start == 0x7800
    assert generated.TRAILER_ADDR == b.trailer_addr == 0x77F0
    assert generated.FUSES == b.fuses == DATA["boot"]["fuses"]
    assert generated.AVRDUDE_PART == b.avrdude_part == "m328p"
    assert generated.CLOCK_HZ == b.clock_hz
    assert generated.LED_RING_OUTER_DIAMETER == b.led["ring_outer_diameter"]
    assert generated.DRIVER_UNSAFE_WIDTH_S == b.unsafe_width_s()
    assert generated.DRIVER_EDGE_DELAY_S == b.edge_delay_s()
    assert (generated.MIN_HF_HALF_PERIOD_TICKS, generated.MIN_CHIP_TICKS) == (
        DATA["port_limits"]["min_hf_half_period_ticks"],
        DATA["port_limits"]["min_chip_ticks"],
    )


def test_avr_build_takes_its_port_limits_from_the_board_header():
    text = render_header(load_board(ROOT))
    limits = DATA["port_limits"]
    assert f"#define RD_BOARD_MIN_HF_TICKS {limits['min_hf_half_period_ticks']}U" in text
    assert f"#define RD_BOARD_MIN_CHIP_TICKS {limits['min_chip_ticks']}U" in text
    avr_mk = (ROOT / "firmware/port/avr/avr.mk").read_text()
    assert "RD_BOARD_MIN_HF_TICKS" in avr_mk and "RD_BOARD_MIN_CHIP_TICKS" in avr_mk
    assert "RD_MIN_HF_TICKS=4" not in avr_mk, "a port limit is written into avr.mk again"


def test_runtime_code_never_imports_the_generator():
    package = Path(ringdot.__file__).parent
    offenders = [
        str(path.relative_to(package))
        for path in package.rglob("*.py")
        if "codegen" not in path.relative_to(package).parts
        and re.search(r"^\s*(from|import)\s+ringdot\.codegen\b", path.read_text(), re.M)
    ]
    assert offenders == []


def _scratch_root(tmp_path: Path) -> Path:
    """A root holding the generators' sources only, so main() writes nowhere in the checkout."""
    for rel in ("protocol/registers.yaml", "protocol/SPEC.md", SOURCE):
        dst = tmp_path / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / rel, dst)
    return tmp_path


def test_shared_vectors_are_rewritten_only_with_the_vectors_flag(tmp_path, monkeypatch, capsys):
    root = _scratch_root(tmp_path)
    monkeypatch.setattr(codegen_main, "repo_root", lambda: root)
    monkeypatch.setattr(sys, "argv", ["ringdot.codegen"])
    assert codegen_main.main() == 0
    assert (root / PY_TARGET).exists() and (root / TARGET).exists()
    assert not (root / "protocol/vectors").exists()
    # --check names the missing vectors and how to re-baseline them deliberately
    monkeypatch.setattr(sys, "argv", ["ringdot.codegen", "--check"])
    capsys.readouterr()
    assert codegen_main.main() == 1
    out = capsys.readouterr().out
    assert "stale shared vector: protocol/vectors/" in out and "--vectors" in out
    assert "stale generated file" not in out
    monkeypatch.setattr(sys, "argv", ["ringdot.codegen", "--vectors"])
    assert codegen_main.main() == 0
    written = sorted(p.name for p in (root / "protocol/vectors").glob("*.vec"))
    expected = sorted(p.name for p, _ in all_outputs(root, derived=False))
    assert written == expected and written
    monkeypatch.setattr(sys, "argv", ["ringdot.codegen", "--check"])
    assert codegen_main.main() == 0


def test_board_facts():
    b = load_board(ROOT)
    assert b.clock_hz == 16_000_000 and b.part == "atmega328p"
    assert (b.pins["ring"].name, b.pins["dot"].name) == ("PB1", "PB2")
    assert b.app_flash_limit == 32768 - 2048 - 16
    text = render_header(b)
    assert "#define RD_PIN_RING_PORT PORTB" in text and "#define RD_PIN_RING_BIT 1" in text
    assert "#define RD_BOARD_APP_FLASH_LIMIT 30704UL" in text
    assert (
        "#define RD_BOARD_BOOT_START 0x7800UL" in text
        and "#define RD_BOARD_FUSE_HIGH 0xD2U" in text
    )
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
        (["port_limits", "min_chip_ticks"], 0, "1..65535 ticks"),
        (["port_limits", "min_hf_half_period_ticks"], KeyError, "missing field"),
    ],
)
def test_bad_board_file_names_the_field(path, value, words):
    with pytest.raises(FormatError) as exc:
        parse_board(_broken(path, value))
    assert words in str(exc.value) and SOURCE in str(exc.value)
