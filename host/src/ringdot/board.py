# generated from hardware/board.yaml by ringdot.codegen.board; do not edit
"""Facts of the beacon board (hardware/board.yaml) for the host tools."""

NAME = "ringdot-beacon-r1"
MCU_PART = "atmega328p"
AVRDUDE_PART = "m328p"
CLOCK_HZ = 16000000
FLASH_BYTES = 32768
BOOTLOADER_BYTES = 512
#: bytes the application may use below the bootloader
APP_FLASH_LIMIT = 32256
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

#: AVR port limits, timer ticks: the AVR build's rd_program_check refuses faster programs
MIN_HF_HALF_PERIOD_TICKS = 400
MIN_CHIP_TICKS = 4000
