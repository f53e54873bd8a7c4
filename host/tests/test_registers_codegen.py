"""Register map: the generated files are current, complete and consistent with registers.yaml."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from ringdot import registers
from ringdot.codegen import registers as gen
from ringdot.codegen import repo_root
from ringdot.errors import FormatError

ROOT = repo_root()
REQUIRED_HOLDING = [
    "beacon_id",
    "id_bits",
    "coding",
    "header",
    "led_keys",
    "symbol_period",
    "carrier_n",
    "fps_nominal",
    "osccal",
    "modbus_address",
    "baud",
    "unlock",
    "command",
    "identify_seconds",
    "hf_half_period",
    "parity",
]
REQUIRED_INPUT = [
    "fw_version",
    "config_layout_version",
    "last_error",
    "status",
    "serial",
    "auth_attempts",
    "auth_failures",
    "lockout_remaining",
    "eeprom_wear",
]


def test_generated_files_are_current() -> None:
    for path, text in gen.outputs(ROOT):
        assert path.read_text() == text, f"{path} is stale: run python -m ringdot.codegen"


def test_required_registers_exist() -> None:
    for name in REQUIRED_HOLDING:
        assert registers.HOLDING[name].table == "holding"
    for name in REQUIRED_INPUT:
        assert registers.INPUT[name].access == "r"
    assert registers.COMMANDS == {
        "apply": 1,
        "save": 2,
        "reboot": 3,
        "factory_reset": 4,
        "identify": 5,
        "revert": 6,
        "factory_reset_all": 7,
        "reboot_to_bootloader": 8,
    }
    serial = registers.INPUT["serial"]
    assert serial.count == 4
    assert serial.from_words([0x5244, 0, 0x1234, 0x5678]) == 0x5244000012345678


def test_every_default_is_accepted_and_fits() -> None:
    for r in registers.HOLDING.values():
        if r.persisted:
            assert r.accepts(r.default), r.name
            assert r.from_words(r.to_words(r.default)) == r.default
    assert not registers.HOLDING["baud"].accepts(193)
    assert registers.HOLDING["osccal"].accepts(0xFFFF)
    assert not registers.HOLDING["osccal"].accepts(256)


def test_config_block_is_contiguous_from_zero() -> None:
    words = sorted(
        a
        for r in registers.HOLDING.values()
        if r.persisted
        for a in range(r.address, r.address + r.count)
    )
    assert words == list(range(registers.CONFIG_WORDS))


def test_header_compiles_and_defaults_round_trip(tmp_path: Path) -> None:
    """Compile a probe against the generated header: defaults, word access, range checks."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler")
    words = []
    for r in registers.HOLDING.values():
        if r.persisted:
            words += r.to_words(r.default)
    probe = tmp_path / "probe.c"
    probe.write_text(
        '#include <stdio.h>\n#include "registers.h"\n'
        "int main(void) { rd_config c; rd_config_defaults(&c);\n"
        '  for (unsigned a = 0; a < RD_CONFIG_WORDS; a++) printf("%u ", rd_config_word(&c, a));\n'
        '  printf("%u %u %u\\n", rd_config_fields_ok(&c), rd_hr_value_ok(RD_HR_BAUD, 193),\n'
        "         rd_hr_value_ok(RD_HR_ID_BITS, 17));\n"
        "  return 0; }\n"
    )
    exe = tmp_path / "probe"
    subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
        + [
            f"-I{ROOT / 'firmware/core/gen'}",
            str(probe),
            str(ROOT / "firmware/core/gen/registers.c"),
        ]
        + ["-o", str(exe)],
        check=True,
    )
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    assert [int(x) for x in out[:-3]] == words
    assert out[-3:] == ["1", "0", "0"]


def test_header_is_clang_format_clean() -> None:
    exe = shutil.which("clang-format")
    if exe is None:
        pytest.fail("clang-format is not installed")
    files = [str(ROOT / "firmware/core/gen" / n) for n in ("registers.h", "registers.c")]
    r = subprocess.run(
        [exe, "--dry-run", "--Werror", *files], cwd=ROOT, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr[:2000]


def test_bad_yaml_names_the_field(tmp_path: Path) -> None:
    src = (ROOT / gen.SOURCE).read_text()
    bad = tmp_path / "registers.yaml"
    bad.write_text(src.replace("    max: 16\n", "    max: sixteen\n", 1))
    with pytest.raises(FormatError, match="holding.id_bits.max"):
        gen.load(bad)
    bad.write_text(src.replace("address: 8\n", "address: 7\n", 1))
    with pytest.raises(FormatError, match="carrier_n.address"):
        gen.load(bad)


def test_factory_timing_is_the_hosts_default_design() -> None:
    """The beacon's factory program is what the host tools assume for an unconfigured beacon."""
    from ringdot.protocol import default_timing
    from ringdot.registers import REGISTERS

    d = {name: REGISTERS[name].default for name in ("coding", "id_bits", "header", "fps_nominal")}
    assert d["coding"] == 2 and d["header"] == 0  # rupsook, long header
    t = default_timing("rupsook", d["fps_nominal"] / 100, d["id_bits"], "long")
    assert REGISTERS["symbol_period"].default == t.symbol_period_q16
    assert REGISTERS["symbol_period"].count == 3


def test_every_program_error_has_a_host_message() -> None:
    """rd_program_check's reasons come from registers.yaml; the beacon tool names each of them."""
    from ringdot.device.modbus_client import _PROGRAM_ERROR_TEXT

    names = set(registers.ENUMS["program_error"]) - {"ok"}
    assert names == set(_PROGRAM_ERROR_TEXT)
