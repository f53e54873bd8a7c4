"""Generator for ``firmware/port/gen/board.h`` and ``host/src/ringdot/board.py`` from
``hardware/board.yaml``.

The board file is the only place where pins, clock, memory sizes, LED geometry, driver timing and
the AVR port's limits are written down; the AVR port and the simavr harness read them through the
generated header, the host tools through the generated module :mod:`ringdot.board` (runtime code
never imports this generator).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ringdot.errors import FormatError

SOURCE = "hardware/board.yaml"
TARGET = "firmware/port/gen/board.h"
PY_TARGET = "host/src/ringdot/board.py"
BANNER = "generated from hardware/board.yaml by ringdot.codegen.board; do not edit"

PIN_RE = re.compile(r"^P([B-D])([0-7])$")
PIN_ROLES = ("ring", "dot", "rs485_de", "uart_rx", "uart_tx", "status_led")
# Functions the ATmega328P offers on the pins the firmware depends on (datasheet pin table).
REQUIRED_FUNCTION = {"ring": ("PB1", "OC1A"), "dot": ("PB2", "OC1B")}
LED_FIELDS = ("dot_diameter", "ring_inner_diameter", "ring_outer_diameter")
DRIVER_TIMES = (
    "turn_on_delay_s",
    "rise_time_s",
    "turn_off_delay_s",
    "fall_time_s",
    "led_response_s",
)
FUSES = ("low", "high", "extended", "lock")
# ATmega328P boot section size by the high fuse's BOOTSZ1:0 value (datasheet, boot loader table)
BOOT_SECTION_BYTES = {0: 4096, 1: 2048, 2: 1024, 3: 512}
# the image trailer layout is fixed (firmware/boot/image_trailer.h, ringdot.device.app_image)
TRAILER_BYTES = 16
BUSES = ("rs485", "can")
CAN_BITRATES = (125000, 250000, 500000)
CAN_OSCILLATORS = (8_000_000, 16_000_000)
# CAN board: the MCP2515 on the hardware SPI (ATmega328P pin table) plus its select/interrupt pins
CAN_PIN_ROLES = ("sck", "miso", "mosi", "cs", "int", "status_led")
CAN_REQUIRED_FUNCTION = {
    "sck": ("PB5", "SCK"),
    "miso": ("PB4", "MISO"),
    "mosi": ("PB3", "MOSI"),
    "int": ("PD2", "INT0"),
}


@dataclass(frozen=True)
class Pin:
    """One MCU pin: port letter and bit number."""

    port: str
    bit: int

    @property
    def name(self) -> str:
        return f"P{self.port}{self.bit}"


@dataclass(frozen=True)
class CanBoard:
    """The CAN variant: MCP2515 controller on the SPI."""

    controller: str
    oscillator_hz: int
    bitrate: int
    variant_id: int
    pins: dict[str, Pin]


@dataclass(frozen=True)
class Board:
    """The validated content of board.yaml."""

    name: str
    part: str
    avrdude_part: str
    clock_hz: int
    flash_bytes: int
    bootloader_bytes: int
    ram_bytes: int
    eeprom_bytes: int
    pins: dict[str, Pin]
    de_active_high: bool
    led: dict[str, float]
    driver: dict[str, float]
    default_baud: int
    bauds: tuple[int, ...]
    min_hf_half_period_ticks: int
    min_chip_ticks: int
    boot_baud: int
    variant_id: int
    trailer_bytes: int
    fuses: dict[str, int]
    bus: str = "rs485"
    can: CanBoard | None = None

    @property
    def boot_start(self) -> int:
        """Byte address of the boot section (the bootloader's reset vector, BOOTRST)."""
        return self.flash_bytes - self.bootloader_bytes

    @property
    def trailer_addr(self) -> int:
        """Byte address of the application image trailer (CRC, version, variant)."""
        return self.boot_start - self.trailer_bytes

    @property
    def app_flash_limit(self) -> int:
        """Bytes available to the application code: below the image trailer."""
        return self.trailer_addr

    def edge_delay_s(self) -> tuple[float, float]:
        """(turn-on, turn-off) delay from a pin edge to the LED's 50 % optical level."""
        d = self.driver
        on = d["turn_on_delay_s"] + d["rise_time_s"] / 2 + d["led_response_s"] / 2
        off = d["turn_off_delay_s"] + d["fall_time_s"] / 2 + d["led_response_s"] / 2
        return on, off

    def unsafe_width_s(self) -> float:
        """Extra width of the unsafe region around a symbol boundary caused by the driver.

        The whole transition (delay + 10–90 % edge + LED response) of the slower edge is a time in
        which the light is neither H nor L; it adds to λ of dissertation §5 (eq. 5.12 ff.).
        """
        d = self.driver
        on = d["turn_on_delay_s"] + d["rise_time_s"] + d["led_response_s"]
        off = d["turn_off_delay_s"] + d["fall_time_s"] + d["led_response_s"]
        return max(on, off)


def _need(obj: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(obj, dict) or key not in obj:
        raise FormatError(SOURCE, where, f"missing field '{key}'")
    value = obj[key]
    if isinstance(value, bool) or not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise FormatError(SOURCE, f"{where}.{key}", f"expected {names}, got {value!r}")
    return value


def _positive(obj: Any, key: str, where: str) -> float:
    value = _need(obj, key, (int, float), where)
    if not value > 0:
        raise FormatError(SOURCE, f"{where}.{key}", f"expected a positive number, got {value!r}")
    return float(value)


def parse_board(data: Any) -> Board:
    """Validate a parsed board.yaml document; errors name the field and what was expected."""
    if not isinstance(data, dict):
        raise FormatError(SOURCE, None, "expected a mapping at the top level")
    mcu = _need(data, "mcu", dict, "board")
    clock = _need(mcu, "clock_hz", int, "mcu")
    if not 1_000_000 <= clock <= 20_000_000:
        raise FormatError(SOURCE, "mcu.clock_hz", f"expected 1e6..2e7 Hz, got {clock}")
    pins_in = _need(data, "pins", dict, "board")
    pins: dict[str, Pin] = {}
    for role in PIN_ROLES:
        entry = _need(pins_in, role, dict, "pins")
        name = _need(entry, "pin", str, f"pins.{role}")
        m = PIN_RE.match(name)
        if not m:
            raise FormatError(SOURCE, f"pins.{role}.pin", f"expected a pin like PB1, got {name!r}")
        pins[role] = Pin(m.group(1), int(m.group(2)))
    for role, (pin, function) in REQUIRED_FUNCTION.items():
        if pins[role].name != pin or pins_in[role].get("function") != function:
            raise FormatError(
                SOURCE, f"pins.{role}", f"expected pin {pin} with function {function} (Timer1)"
            )
    used = [p.name for p in pins.values()]
    if len(set(used)) != len(used):
        raise FormatError(SOURCE, "pins", f"two roles share a pin: {used}")
    if pins["uart_rx"].name != "PD0" or pins["uart_tx"].name != "PD1":
        raise FormatError(SOURCE, "pins.uart_rx/uart_tx", "expected PD0/PD1 (USART0)")
    de_active = pins_in["rs485_de"].get("active", "high")
    if de_active not in ("high", "low"):
        raise FormatError(
            SOURCE, "pins.rs485_de.active", f"expected high or low, got {de_active!r}"
        )
    led_in = _need(data, "led", dict, "board")
    led = {k: _positive(led_in, k, "led") for k in LED_FIELDS}
    if not led["dot_diameter"] < led["ring_inner_diameter"] < led["ring_outer_diameter"]:
        raise FormatError(
            SOURCE, "led", "expected dot_diameter < ring_inner_diameter < ring_outer_diameter"
        )
    drv_in = _need(data, "driver", dict, "board")
    driver = {k: _positive(drv_in, k, "driver") for k in DRIVER_TIMES}
    uart = _need(data, "uart", dict, "board")
    bauds = _need(uart, "bauds", list, "uart")
    if not bauds or not all(isinstance(b, int) and 300 <= b <= 1_000_000 for b in bauds):
        raise FormatError(SOURCE, "uart.bauds", "expected a list of integer baud rates")
    limits = _need(data, "port_limits", dict, "board")
    min_hf = _need(limits, "min_hf_half_period_ticks", int, "port_limits")
    min_chip = _need(limits, "min_chip_ticks", int, "port_limits")
    for key, value in (("min_hf_half_period_ticks", min_hf), ("min_chip_ticks", min_chip)):
        if not 1 <= value <= 65535:
            raise FormatError(SOURCE, f"port_limits.{key}", f"expected 1..65535 ticks, got {value}")
    flash = _need(mcu, "flash_bytes", int, "mcu")
    boot = _need(mcu, "bootloader_bytes", int, "mcu")
    if not 0 <= boot < flash:
        raise FormatError(SOURCE, "mcu.bootloader_bytes", f"expected 0..{flash - 1}")
    boot_in = _need(data, "boot", dict, "board")
    fuses_in = _need(boot_in, "fuses", dict, "boot")
    fuses = {k: _need(fuses_in, k, int, "boot.fuses") for k in FUSES}
    for key, value in fuses.items():
        if not 0 <= value <= 0xFF:
            raise FormatError(SOURCE, f"boot.fuses.{key}", f"expected a byte, got {value!r}")
    # ATmega328P high fuse: BOOTSZ1:0 (bits 2:1) select 4096 >> BOOTSZ bytes; BOOTRST (bit 0)
    # programmed (0) starts at the boot section
    if BOOT_SECTION_BYTES[(fuses["high"] >> 1) & 3] != boot or fuses["high"] & 1:
        raise FormatError(
            SOURCE,
            "boot.fuses.high",
            f"expected BOOTSZ for a {boot}-byte boot section and BOOTRST programmed, "
            f"got 0x{fuses['high']:02X}",
        )
    baud = _need(boot_in, "baud", int, "boot")
    if baud not in bauds:
        raise FormatError(SOURCE, "boot.baud", f"expected one of uart.bauds, got {baud}")
    variant = _need(boot_in, "variant_id", int, "boot")
    if not 1 <= variant <= 0xFFFE:
        raise FormatError(SOURCE, "boot.variant_id", f"expected 1..65534, got {variant}")
    trailer = _need(boot_in, "trailer_bytes", int, "boot")
    if trailer != TRAILER_BYTES:
        raise FormatError(SOURCE, "boot.trailer_bytes", f"expected {TRAILER_BYTES}")
    bus = data.get("bus", "rs485")
    if bus not in BUSES:
        raise FormatError(SOURCE, "bus", f"expected one of {', '.join(BUSES)}, got {bus!r}")
    can = _parse_can(_need(data, "can", dict, "board"), pins, variant) if "can" in data else None
    if bus == "can" and can is None:
        raise FormatError(SOURCE, "can", "a board with bus: can needs the can block")
    return Board(
        bus=bus,
        can=can,
        name=str(data.get("board", "board")),
        part=_need(mcu, "part", str, "mcu"),
        avrdude_part=_need(mcu, "avrdude_part", str, "mcu"),
        clock_hz=clock,
        flash_bytes=flash,
        bootloader_bytes=boot,
        ram_bytes=_need(mcu, "ram_bytes", int, "mcu"),
        eeprom_bytes=_need(mcu, "eeprom_bytes", int, "mcu"),
        pins=pins,
        de_active_high=de_active == "high",
        led=led,
        driver=driver,
        default_baud=_need(uart, "default_baud", int, "uart"),
        bauds=tuple(bauds),
        min_hf_half_period_ticks=min_hf,
        min_chip_ticks=min_chip,
        boot_baud=baud,
        variant_id=variant,
        trailer_bytes=trailer,
        fuses=fuses,
    )


def _pin(entry: Any, where: str) -> Pin:
    name = _need(entry, "pin", str, where)
    m = PIN_RE.match(name)
    if not m:
        raise FormatError(SOURCE, f"{where}.pin", f"expected a pin like PB1, got {name!r}")
    return Pin(m.group(1), int(m.group(2)))


def _parse_can(can: dict, pins: dict[str, Pin], rs485_variant: int) -> CanBoard:
    """The CAN variant's block: MCP2515 clock, default bit rate, pins (free of the LED pins)."""
    controller = _need(can, "controller", str, "can")
    if controller != "mcp2515":
        raise FormatError(SOURCE, "can.controller", f"expected mcp2515, got {controller!r}")
    osc = _need(can, "oscillator_hz", int, "can")
    if osc not in CAN_OSCILLATORS:
        raise FormatError(SOURCE, "can.oscillator_hz", f"expected 8000000 or 16000000, got {osc}")
    bitrate = _need(can, "bitrate", int, "can")
    if bitrate not in CAN_BITRATES:
        raise FormatError(SOURCE, "can.bitrate", f"expected one of {CAN_BITRATES}, got {bitrate}")
    variant = _need(can, "variant_id", int, "can")
    if not 1 <= variant <= 0xFFFE or variant == rs485_variant:
        raise FormatError(
            SOURCE, "can.variant_id", f"expected 1..65534, not the RS-485 one ({rs485_variant})"
        )
    pins_in = _need(can, "pins", dict, "can")
    cpins = {
        role: _pin(_need(pins_in, role, dict, "can.pins"), f"can.pins.{role}")
        for role in CAN_PIN_ROLES
    }
    for role, (pin, function) in CAN_REQUIRED_FUNCTION.items():
        if cpins[role].name != pin or pins_in[role].get("function") != function:
            raise FormatError(
                SOURCE, f"can.pins.{role}", f"expected pin {pin} with function {function}"
            )
    used = [p.name for p in cpins.values()] + [pins["ring"].name, pins["dot"].name]
    if len(set(used)) != len(used):
        raise FormatError(SOURCE, "can.pins", f"two roles share a pin (with ring/dot): {used}")
    return CanBoard(controller, osc, bitrate, variant, cpins)


def load_board(root: Path) -> Board:
    """Read and validate ``hardware/board.yaml`` below ``root``."""
    path = root / SOURCE
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise FormatError(SOURCE, None, f"not valid YAML ({exc})") from None
    return parse_board(data)


def render_header(board: Board) -> str:
    """The C header text for ``board``."""
    lines = [
        f"/* {BANNER} */",
        "#ifndef RD_BOARD_H",
        "#define RD_BOARD_H",
        "",
        f'#define RD_BOARD_NAME "{board.name}"',
        f"#define RD_BOARD_CLOCK_HZ {board.clock_hz}UL",
        f"#define RD_BOARD_FLASH_BYTES {board.flash_bytes}UL",
        f"#define RD_BOARD_BOOTLOADER_BYTES {board.bootloader_bytes}UL",
        f"#define RD_BOARD_APP_FLASH_LIMIT {board.app_flash_limit}UL",
        f"#define RD_BOARD_RAM_BYTES {board.ram_bytes}U",
        f"#define RD_BOARD_EEPROM_BYTES {board.eeprom_bytes}U",
        "",
        "/* Pins: <ROLE>_PORT/_DDR/_PIN are avr-libc register names, <ROLE>_BIT the bit number. */",
    ]
    for role, pin in board.pins.items():
        tag = f"RD_PIN_{role.upper()}"
        lines += [
            f"#define {tag}_PORT PORT{pin.port}",
            f"#define {tag}_DDR DDR{pin.port}",
            f"#define {tag}_PIN PIN{pin.port}",
            f"#define {tag}_BIT {pin.bit}",
            f"#define {tag}_LETTER '{pin.port}'",
        ]
    lines += [
        f"#define RD_PIN_RS485_DE_ACTIVE_HIGH {1 if board.de_active_high else 0}",
        "",
        "/* LED geometry defaults, micrometres. */",
    ]
    for k in LED_FIELDS:
        lines.append(f"#define RD_LED_{k.upper()}_UM {round(board.led[k] * 1e6)}UL")
    lines += ["", "/* MOSFET driver timing, nanoseconds. */"]
    for k in DRIVER_TIMES:
        lines.append(f"#define RD_DRIVER_{k[:-2].upper()}_NS {round(board.driver[k] * 1e9)}U")
    lines.append(f"#define RD_DRIVER_UNSAFE_WIDTH_NS {round(board.unsafe_width_s() * 1e9)}U")
    lines += [
        "",
        "/* AVR port limits, timer ticks (avr.mk: RD_MIN_HF_TICKS, RD_MIN_CHIP_TICKS). */",
        f"#define RD_BOARD_MIN_HF_TICKS {board.min_hf_half_period_ticks}U",
        f"#define RD_BOARD_MIN_CHIP_TICKS {board.min_chip_ticks}U",
    ]
    lines += [
        "",
        "/* Boot section (firmware/boot) and the application image trailer. */",
        f"#define RD_BOARD_BOOT_START 0x{board.boot_start:04X}UL",
        f"#define RD_BOARD_BOOT_BAUD {board.boot_baud}UL",
        f"#define RD_BOARD_VARIANT_ID {board.variant_id}U",
        f"#define RD_BOARD_TRAILER_ADDR 0x{board.trailer_addr:04X}UL",
        f"#define RD_BOARD_TRAILER_BYTES {board.trailer_bytes}U",
    ]
    for k in FUSES:
        lines.append(f"#define RD_BOARD_FUSE_{k.upper()} 0x{board.fuses[k]:02X}U")
    if board.can is not None:
        c = board.can
        lines += [
            "",
            "/* Commissioning bus of this board (0: RS-485) and the CAN variant (RD_BUS_CAN",
            " * builds): MCP2515 on the SPI. */",
            f"#define RD_BOARD_BUS_CAN {1 if board.bus == 'can' else 0}",
            f"#define RD_BOARD_CAN_OSC_HZ {c.oscillator_hz}UL",
            f"#define RD_BOARD_CAN_BITRATE {c.bitrate}UL",
            f"#define RD_BOARD_CAN_VARIANT_ID {c.variant_id}U",
        ]
        for role, pin in c.pins.items():
            tag = f"RD_PIN_CAN_{role.upper()}"
            lines += [
                f"#define {tag}_PORT PORT{pin.port}",
                f"#define {tag}_DDR DDR{pin.port}",
                f"#define {tag}_PIN PIN{pin.port}",
                f"#define {tag}_BIT {pin.bit}",
                f"#define {tag}_LETTER '{pin.port}'",
            ]
    lines += ["", f"#define RD_BOARD_DEFAULT_BAUD {board.default_baud}UL"]
    lines.append(f"#define RD_BOARD_BAUD_COUNT {len(board.bauds)}")
    lines.append(f"#define RD_BOARD_BAUDS {{{', '.join(f'{b}UL' for b in board.bauds)}}}")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _py_str(text: str) -> str:
    """A Python string literal as ruff format writes it (double quotes)."""
    return json.dumps(text)


def render_python(board: Board) -> str:
    """The Python module text for ``board`` (``ringdot.board``)."""
    on, off = board.edge_delay_s()
    lines = [
        f"# {BANNER}",
        '"""Facts of the beacon board (hardware/board.yaml) for the host tools."""',
        "",
        f"NAME = {_py_str(board.name)}",
        f"MCU_PART = {_py_str(board.part)}",
        f"AVRDUDE_PART = {_py_str(board.avrdude_part)}",
        f"CLOCK_HZ = {board.clock_hz}",
        f"FLASH_BYTES = {board.flash_bytes}",
        f"BOOTLOADER_BYTES = {board.bootloader_bytes}",
        "#: bytes the application code may use: below the image trailer",
        f"APP_FLASH_LIMIT = {board.app_flash_limit}",
        "#: the boot section (firmware/boot): its start, the bootloader's baud rate",
        f"BOOT_START = 0x{board.boot_start:04X}",
        f"BOOT_BAUD = {board.boot_baud}",
        "#: image trailer (CRC, version, variant), checked by the bootloader before a start",
        f"TRAILER_ADDR = 0x{board.trailer_addr:04X}",
        f"TRAILER_BYTES = {board.trailer_bytes}",
        f"VARIANT_ID = {board.variant_id}",
        f"FUSES = {{{', '.join(f'{_py_str(k)}: 0x{board.fuses[k]:02X}' for k in FUSES)}}}",
        f"RAM_BYTES = {board.ram_bytes}",
        f"EEPROM_BYTES = {board.eeprom_bytes}",
        "",
        "#: default LED geometry of one fixture, metres (site.yaml may override it per beacon)",
    ]
    for k in LED_FIELDS:
        lines.append(f"LED_{k.upper()} = {board.led[k]!r}")
    lines += ["", "#: MOSFET driver timing, seconds"]
    for k in DRIVER_TIMES:
        lines.append(f"DRIVER_{k.upper()} = {board.driver[k]!r}")
    lines += [
        "#: pin edge -> LED at 50 % light, (turn-on, turn-off)",
        f"DRIVER_EDGE_DELAY_S = ({on!r}, {off!r})",
        "#: extra width of the unsafe region at a symbol boundary (adds to lambda, eq. 5.12 ff.)",
        f"DRIVER_UNSAFE_WIDTH_S = {board.unsafe_width_s()!r}",
        "",
        f"DEFAULT_BAUD = {board.default_baud}",
        f"BAUDS = {tuple(board.bauds)!r}",
        "",
        "#: the commissioning bus of this board ('rs485' or 'can') and the CAN variant's bit rates",
        f"BUS = {_py_str(board.bus)}",
        f"CAN_BITRATE = {board.can.bitrate if board.can else 0}",
        f"CAN_BITRATES = {CAN_BITRATES!r}",
        "",
        "#: AVR port limits, timer ticks: the AVR build's rd_program_check refuses faster programs",
        f"MIN_HF_HALF_PERIOD_TICKS = {board.min_hf_half_period_ticks}",
        f"MIN_CHIP_TICKS = {board.min_chip_ticks}",
        "",
    ]
    return "\n".join(lines)


def outputs(root: Path) -> list[tuple[Path, str]]:
    """The generated board header and Python module (see :mod:`ringdot.codegen`)."""
    board = load_board(root)
    return [(root / TARGET, render_header(board)), (root / PY_TARGET, render_python(board))]
