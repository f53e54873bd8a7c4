# generated from hardware/board.yaml by ringdot.codegen.board; do not edit
"""Facts of the beacon board (hardware/board.yaml) for the host tools."""

NAME = "ringdot-beacon-r1"
MCU_PART = "atmega328p"
AVRDUDE_PART = "m328p"
CLOCK_HZ = 16000000
FLASH_BYTES = 32768
BOOTLOADER_BYTES = 2048
#: bytes the application code may use: below the image trailer
APP_FLASH_LIMIT = 30704
#: the boot section (firmware/boot): its start, the bootloader's baud rate
BOOT_START = 0x7800
BOOT_BAUD = 115200
#: image trailer (CRC, version, variant), checked by the bootloader before a start
TRAILER_ADDR = 0x77F0
TRAILER_BYTES = 16
VARIANT_ID = 1
FUSES = {"low": 0xFF, "high": 0xD2, "extended": 0xFD, "lock": 0xEF}
RAM_BYTES = 2048
EEPROM_BYTES = 1024

#: default LED geometry of one fixture, metres (site.yaml may override it per beacon)
LED_DOT_DIAMETER = 0.02
LED_RING_INNER_DIAMETER = 0.06
LED_RING_OUTER_DIAMETER = 0.08

#: MOSFET driver timing, seconds
DRIVER_TURN_ON_DELAY_S = 4e-08
DRIVER_RISE_TIME_S = 6e-08
DRIVER_TURN_OFF_DELAY_S = 1.2e-07
DRIVER_FALL_TIME_S = 9e-08
DRIVER_LED_RESPONSE_S = 1e-07
#: pin edge -> LED at 50 % light, (turn-on, turn-off)
DRIVER_EDGE_DELAY_S = (1.2e-07, 2.1499999999999998e-07)
#: extra width of the unsafe region at a symbol boundary (adds to lambda, eq. 5.12 ff.)
DRIVER_UNSAFE_WIDTH_S = 3.1e-07

DEFAULT_BAUD = 19200
BAUDS = (9600, 19200, 38400, 57600, 115200)

#: the commissioning bus of this board ('rs485' or 'can') and the CAN variant's bit rates
BUS = "rs485"
CAN_BITRATE = 250000
CAN_BITRATES = (125000, 250000, 500000)

#: AVR port limits, timer ticks: the AVR build's rd_program_check refuses faster programs
MIN_HF_HALF_PERIOD_TICKS = 400
MIN_CHIP_TICKS = 4000
