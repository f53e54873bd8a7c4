# ringdot beacon board: the single source for pins, clock, LED geometry and driver timing.
# `python -m ringdot.codegen` turns it into firmware/port/gen/board.h and host/src/ringdot/board.py (checked for
# staleness by `make check`).
# Units: Hz, seconds, metres. Pins are "P<port><bit>" names of the ATmega328P.
board: ringdot-beacon-r1
mcu:
  part: atmega328p
  avrdude_part: m328p
  clock_hz: 16000000          # external crystal, low-power crystal oscillator fuses
  clock_source: crystal
  flash_bytes: 32768
  bootloader_bytes: 2048      # the boot section: our RS-485 bootloader (firmware/boot) at 0x7800
  ram_bytes: 2048
  eeprom_bytes: 1024
pins:
  ring: {pin: PB1, function: OC1A}     # outer LED, Timer1 output compare A
  dot: {pin: PB2, function: OC1B}      # inner LED, Timer1 output compare B
  rs485_de: {pin: PD2, active: high}   # driver enable (and /RE tied to it) of the RS-485 transceiver
  uart_rx: {pin: PD0, function: RXD0}
  uart_tx: {pin: PD1, function: TXD0}
  status_led: {pin: PB5, active: high}
led:
  # default geometry of one fixture, metres (site.yaml may override per beacon)
  dot_diameter: 0.020
  ring_inner_diameter: 0.060
  ring_outer_diameter: 0.080
  ring_current_a: 0.35
  dot_current_a: 0.35
driver:
  # low-side N-MOSFET per channel, gate driven from the MCU pin through a gate resistor (see hardware/driver.md)
  topology: low-side-nmos
  gate_resistor_ohm: 47
  turn_on_delay_s: 40.0e-9     # t_d(on): pin edge -> drain current starts
  rise_time_s: 60.0e-9         # t_r: LED current 10 % -> 90 %
  turn_off_delay_s: 120.0e-9   # t_d(off)
  fall_time_s: 90.0e-9         # t_f
  led_response_s: 100.0e-9     # LED optical rise/fall (phosphor-less die; white phosphor adds ~ 0.5 us, see driver.md)
port_limits:
  # What the AVR port's interrupts can serve (firmware/port/avr/README.md); rd_program_check refuses faster
  # programs on apply/save (avr.mk builds the core with RD_MIN_HF_TICKS / RD_MIN_CHIP_TICKS from these).
  # The compare interrupts keep up with HF on both LEDs down to H = 350 ticks; chips shorter than ~3000 ticks
  # on both LEDs leave the main loop no time (Modbus). Timer ticks of clock_hz.
  min_hf_half_period_ticks: 400
  min_chip_ticks: 4000
uart:
  default_baud: 19200
  bauds: [9600, 19200, 38400, 57600, 115200]
# The commissioning bus this board carries: rs485 (USART0 + transceiver, Modbus RTU: beacon.elf) or can (MCP2515 on
# the SPI, CANopen: beacon-can.elf, the core built with RD_BUS_CAN). `make -C firmware` builds both variants.
bus: rs485
can:
  controller: mcp2515
  oscillator_hz: 16000000     # the MCP2515's own crystal: 8 or 16 MHz make 125/250/500 kbit/s exactly
  bitrate: 250000             # until LSS configures another: 125000, 250000 or 500000
  variant_id: 2               # the image trailer's variant of the CAN build
  pins:
    sck: {pin: PB5, function: SCK}
    miso: {pin: PB4, function: MISO}
    mosi: {pin: PB3, function: MOSI}   # (SS = PB2 is the dot LED, an output: SPI master mode holds)
    cs: {pin: PC0}                     # MCP2515 /CS, active low
    int: {pin: PD2, function: INT0}    # MCP2515 /INT, active low (the RS-485 board's DE pin)
    status_led: {pin: PC5, active: high}  # PB5 is SCK on the CAN board
boot:
  # firmware/boot: the boot-section bootloader (STK500v1 as avrdude's `arduino` programmer speaks it, RS-485 DE
  # driven around its replies). The application image ends in a 16-byte trailer (CRC, version, variant_id) just
  # below the boot section; the bootloader starts only an image whose trailer checks (firmware/boot/README.md).
  baud: 115200
  variant_id: 1               # board + bus variant: the bootloader refuses images stamped for another one
  trailer_bytes: 16
  fuses:                      # avrdude -U lfuse:w:0xFF:m -U hfuse:w:0xD2:m -U efuse:w:0xFD:m -U lock:w:0xEF:m
    low: 0xFF                 # 16 MHz low-power crystal, slowest start-up, no CKDIV8, no CKOUT
    high: 0xD2                # SPIEN, EESAVE (a chip erase keeps the EEPROM config), BOOTSZ=01 (2 KB), BOOTRST
    extended: 0xFD            # brown-out reset at 2.7 V (flash writes never run at a sagging supply)
    lock: 0xEF                # BLB1 mode 2: SPM cannot overwrite the boot section; application freely writable
