# ringdot beacon register map — the single source.
#
# From this file `python -m ringdot.codegen` generates:
#   firmware/core/gen/registers.h, firmware/core/gen/registers.c   (C: constants, rd_config, defaults, validation)
#   host/src/ringdot/registers.py                                  (Python: the same as data)
#   the register table of protocol/SPEC.md §7                       (between the "registers:begin/end" markers)
#
# Tables: `holding` (Modbus FC 03 read, FC 06/16 write) and `input` (FC 04 read only).
# Per register:
#   name      identifier (lower_snake_case); C constants are RD_HR_<NAME> / RD_IR_<NAME>
#   address   first register address (0-based protocol address, as on the wire)
#   type      u16 | u32 (2 registers, high word first) | u48 (3 registers, high word first) | enum
#   ctype     width of the rd_config field (u8 | u16 | u64), config registers only
#   unit      physical unit of one count ("-" for plain numbers and enums)
#   min, max  inclusive range of accepted values; `also` lists extra accepted values outside [min, max]
#   enum      for type enum: name of an entry in `enums`; the accepted values are exactly its values
#   default   factory value
#   access    r | rw | w (w: reads return 0)
#   unlock    true: writes need the unlock key (commissioning register)
#   persisted true: part of the saved config (EEPROM); these form one contiguous block from address 0
#   doc       one-line description

layout_version: 1 # config_layout_version: bump whenever the persisted block changes
firmware_version: { major: 0, minor: 1 }
unlock_key: 0x5244 # "RD": the factory unlock, accepted only while no beacon key is set (SPEC §8.7)
unlock_timeout_s: 60 # the unlock lapses this long after the last accepted write to a commissioning register
clock_hz: 16000000 # timer tick rate the tick-valued registers refer to

# C constant prefix of each enum (RD_<prefix>_<VALUE>); default: the enum name in capitals
c_prefix: { led_keys: KEYS, command: CMD, status: STATUS, error: ERR, program_error: PERR }
enums:
  coding: { "off": 0, steady: 1, rupsook: 2, tupsook: 3, upsook: 4, ufsook: 5, lookup: 6, spb: 7 }
  header: { long: 0, short: 1 }
  led_keys: { both: 0, ring: 1, ring_dot: 2 }
  parity: { none: 0, odd: 1, even: 2 }
  baud: { b9600: 96, b19200: 192, b38400: 384, b57600: 576, b115200: 1152 }
  command: { apply: 1, save: 2, reboot: 3, factory_reset: 4, identify: 5, revert: 6, factory_reset_all: 7, reboot_to_bootloader: 8 }
  # bits of input register `status`
  status: { unlocked: 1, staged_dirty: 2, from_eeprom: 4, identify: 8, listen_only: 16, key_set: 32, unsaved: 64, locked_out: 128 }
  # values of input register `last_error` (256 + e: rd_program_check returned e)
  error: { none: 0, range: 1, locked: 2, bad_key: 3, partial_write: 4, bad_command: 5, eeprom: 6, address: 7, locked_out: 8, rate_limited: 9, program: 256 }
  # e of `last_error` = 256 + e: why rd_program_check refused the staged config (firmware/core/program.h);
  # short_header: the ID's LSB is 0; lookup_id: 1110 appears elsewhere in the cyclic packet; period_small: a
  # symbol or chip is shorter than the port allows; hf: hf_half_period below the port's limit or too long
  program_error: { ok: 0, coding: 1, bits: 2, id: 3, header: 4, short_header: 5, lookup_id: 6, keys: 7, period_small: 8, period_large: 9, carrier: 10, hf: 11 }

holding:
  # ---- persisted configuration block (staged; `apply` makes it live, `save` stores it) ----
  - name: beacon_id
    address: 0
    type: u16
    ctype: u16
    unit: "-"
    min: 0
    max: 65535
    default: 1
    access: rw
    unlock: true
    persisted: true
    doc: "Beacon identifier; must be < 2^id_bits and legal for the coding (checked by apply)"
  - name: id_bits
    address: 1
    type: u16
    ctype: u8
    unit: bit
    min: 1
    max: 16
    default: 9
    access: rw
    unlock: true
    persisted: true
    doc: "Number of ID bits B, transmitted MSB first"
  - name: coding
    address: 2
    type: enum
    enum: coding
    ctype: u8
    unit: "-"
    default: 2
    access: rw
    unlock: true
    persisted: true
    doc: "Transmission mode (SPEC §3): off, steady, rupsook, tupsook, upsook, ufsook, lookup, spb"
  - name: header
    address: 3
    type: enum
    enum: header
    ctype: u8
    unit: "-"
    default: 0
    access: rw
    unlock: true
    persisted: true
    doc: "RUPSOOK header: long LHHHL or short HHHL (short needs ID LSB = 1)"
  - name: led_keys
    address: 4
    type: enum
    enum: led_keys
    ctype: u8
    unit: "-"
    default: 2
    access: rw
    unlock: true
    persisted: true
    doc: "Mapping of logical levels to the ring and dot LEDs (SPEC §2)"
  - name: symbol_period
    address: 5
    type: u48
    ctype: u64
    unit: "2^-16 tick"
    min: 16777216 # 256 ticks (16 us at 16 MHz)
    max: 281474976710655
    # (1/30 s) / (23 + 0.55) * 16e6 * 65536: RUPSOOK, 9 bits, long header (M = 23), 30 fps, c_opt = 0.55
    # (eq. 5.17 with a_lambda = 0; SPB = 2/c = 3.64, eq. 5.21) -- ringdot.protocol.default_timing gives the same
    default: 1484184006
    access: rw
    unlock: true
    persisted: true
    doc: "Symbol period P, Q32.16 timer ticks (unsigned, 2^-16 tick per count), 3 registers high word first; written whole"
  - name: carrier_n
    address: 8
    type: u16
    ctype: u8
    unit: "-"
    min: 1
    max: 255
    default: 4
    access: rw
    unlock: true
    persisted: true
    doc: "Carrier multiple n (carrier n*f_CAM for TUPSOOK/UPSOOK/UFSOOK; blink periods per symbol for Lookup)"
  - name: hf_half_period
    address: 9
    type: u16
    ctype: u16
    unit: tick
    min: 8
    max: 65535
    default: 400
    access: rw
    unlock: true
    persisted: true
    doc: "Half period H of the high-frequency (HF) square wave, in timer ticks (400 = 25 us: 20 kHz)"
  - name: fps_nominal
    address: 10
    type: u16
    ctype: u16
    unit: "0.01 fps"
    min: 100
    max: 65535
    default: 3000
    access: rw
    unlock: true
    persisted: true
    doc: "Nominal camera frame rate the timing was designed for, in hundredths of a frame per second (informative)"
  - name: osccal
    address: 11
    type: u16
    ctype: u16
    unit: "-"
    min: 0
    max: 255
    also: [65535]
    default: 65535
    access: rw
    unlock: true
    persisted: true
    doc: "Internal RC oscillator trim written to OSCCAL at boot and on apply; 65535 = keep the factory value"
  - name: modbus_address
    address: 12
    type: u16
    ctype: u8
    unit: "-"
    min: 1
    max: 247
    default: 1
    access: rw
    unlock: true
    persisted: true
    doc: "Modbus server address; takes effect after save + reboot"
  - name: baud
    address: 13
    type: enum
    enum: baud
    ctype: u16
    unit: "100 Bd"
    default: 192
    access: rw
    unlock: true
    persisted: true
    doc: "Serial bit rate in units of 100 Bd (96, 192, 384, 576, 1152); takes effect after save + reboot"
  - name: parity
    address: 14
    type: enum
    enum: parity
    ctype: u8
    unit: "-"
    default: 2
    access: rw
    unlock: true
    persisted: true
    doc: "Serial parity: 0 none (2 stop bits), 1 odd, 2 even (1 stop bit); takes effect after save + reboot"
  # ---- control block (not persisted) ----
  - name: unlock
    address: 256
    type: u16
    unit: "-"
    min: 0
    max: 65535
    default: 0
    access: rw
    unlock: false
    persisted: false
    doc: "Write the factory unlock key (0x5244; only while no beacon key is set, else unlock by challenge-response, FC 65) to unlock, 0 to lock; reads 1 while unlocked, else 0"
  - name: command
    address: 257
    type: enum
    enum: command
    unit: "-"
    default: 0
    access: w
    unlock: false
    persisted: false
    doc: "Write 1 apply, 2 save, 3 reboot, 4 factory_reset (keeps address, baud, parity, key), 6 revert (live := saved), 7 factory_reset_all (also address and key), 8 reboot_to_bootloader (hands the bus to the bootloader for a firmware update: STK500v1 at boot.baud until done or 8 s idle; refused without a bootloader): these need the unlock; 5 identify (rate-limited while locked)"
  - name: identify_seconds
    address: 258
    type: u16
    unit: s
    min: 1
    max: 60
    default: 10
    access: rw
    unlock: false
    persisted: false
    doc: "Duration of the identify pattern started by command=identify (at most 60 s; while locked one identify per 600 s)"

input:
  - name: fw_version
    address: 0
    type: u16
    unit: "-"
    doc: "Firmware version, major * 256 + minor"
  - name: config_layout_version
    address: 1
    type: u16
    unit: "-"
    doc: "Layout version of the persisted config block (layout_version)"
  - name: status
    address: 2
    type: u16
    unit: bitfield
    doc: "bit0 unlocked, bit1 staged config differs from live, bit2 live config came from EEPROM (0: defaults), bit3 identify running, bit4 listen-only mode, bit5 a beacon key is set, bit6 live config differs from the saved one, bit7 unlocking locked out"
  - name: app_status
    address: 3
    type: u16
    unit: bitfield
    doc: "Application status bits set by the firmware application (rd_comm_set_status)"
  - name: last_error
    address: 4
    type: u16
    unit: "-"
    doc: "Last rejected write or command: 0 none, 1 value out of range, 2 locked, 3 wrong unlock key or response, 4 partial multi-register write, 5 unknown command, 6 EEPROM verify failed, 7 address not writable, 8 unlocking locked out, 9 rate limited, 256+e rd_program_check error e"
  - name: config_seq
    address: 5
    type: u16
    unit: "-"
    doc: "Sequence number (low 16 bits) of the stored config copy in use or last saved"
  - name: config_slot
    address: 6
    type: u16
    unit: "-"
    doc: "EEPROM copy the config came from or was last saved to: 0 none (defaults), 1 copy A, 2 copy B"
  - name: unlock_remaining
    address: 7
    type: u16
    unit: s
    doc: "Seconds until the unlock lapses (0 when locked)"
  - name: identify_remaining
    address: 8
    type: u16
    unit: s
    doc: "Seconds of identify pattern left (0 when not identifying)"
  - name: uptime
    address: 9
    type: u32
    unit: s
    doc: "Seconds since boot, 2 registers high word first"
  # Counters wrap at 65536. The first eight are the serial-line diagnostics counters (FC 08 sub 0x0B..0x12).
  - name: bus_message_count
    address: 16
    type: u16
    unit: frame
    doc: "Frames seen on the bus with a good CRC (any address)"
  - name: bus_comm_error_count
    address: 17
    type: u16
    unit: frame
    doc: "Frames with a CRC error or shorter than 4 bytes"
  - name: bus_exception_count
    address: 18
    type: u16
    unit: frame
    doc: "Exception responses this server returned"
  - name: server_message_count
    address: 19
    type: u16
    unit: frame
    doc: "Frames addressed to this server (own address or broadcast)"
  - name: server_no_response_count
    address: 20
    type: u16
    unit: frame
    doc: "Frames addressed to this server that got no response (broadcasts, listen-only mode)"
  - name: server_nak_count
    address: 21
    type: u16
    unit: frame
    doc: "Negative acknowledgements (always 0)"
  - name: server_busy_count
    address: 22
    type: u16
    unit: frame
    doc: "Server busy responses (always 0)"
  - name: bus_char_overrun_count
    address: 23
    type: u16
    unit: frame
    doc: "Frames dropped because they were longer than 256 bytes"
  - name: frame_gap_count
    address: 24
    type: u16
    unit: frame
    doc: "Frames discarded because of a silent gap longer than t1.5 inside the frame"
  - name: apply_count
    address: 25
    type: u16
    unit: "-"
    doc: "Successful apply commands since boot"
  - name: save_count
    address: 26
    type: u16
    unit: "-"
    doc: "Successful save commands since boot"
  - name: reject_count
    address: 27
    type: u16
    unit: "-"
    doc: "Rejected register writes or commands since boot (each sets last_error)"
  - name: serial
    address: 32
    type: u64
    unit: "-"
    doc: "Unique serial number of this beacon (EEPROM bytes 1016..1023 written by the flasher, else the MCU's own), 4 registers high word first"
  - name: auth_attempts
    address: 36
    type: u16
    unit: "-"
    doc: "Unlock attempts since boot (factory key, challenge responses), right, wrong or refused"
  - name: auth_failures
    address: 37
    type: u16
    unit: "-"
    doc: "Consecutive wrong unlock attempts (persisted; reset by a right one); from 3 on each adds back-off"
  - name: lockout_remaining
    address: 38
    type: u16
    unit: s
    doc: "Seconds until unlocking is accepted again (0: not locked out)"
  - name: eeprom_wear
    address: 39
    type: u32
    unit: "-"
    doc: "Saves that wrote the EEPROM config copies over the beacon's life (persisted), 2 registers high word first"
  - name: save_tokens
    address: 41
    type: u16
    unit: "-"
    doc: "Saves accepted now before the rate limit (one more every 30 s, at most 8)"

# ---- CANopen variant (board.yaml bus: can): the object dictionary derived from the tables above ----
# Read by ringdot.codegen.canopen only (firmware/core/gen/canopen_od.[ch], protocol/gen/beacon.eds,
# host/src/ringdot/canopen_objects.py). Holding register at address a = object holding_base + a,
# input register at a = object input_base + a (sub-index 0, value little-endian as CANopen sends it).
canopen:
  vendor_id: 0x00000052 # placeholder until a CiA vendor ID is assigned ("R")
  product_code: 0x00000001 # ring/dot beacon
  device_name: "ringdot beacon"
  holding_base: 0x2000
  input_base: 0x2200
  credentials_base: 0x2300 # nonce, unlock response, set key (SPEC §9)
  heartbeat_ms: 1000 # default producer heartbeat time (object 0x1017)
  sdo_timeout_ms: 1000 # a segmented transfer idle this long is aborted (0x05040000)
  # registers of the RS-485 bus that a CAN beacon does not have
  exclude: [modbus_address, baud, parity, bus_message_count, bus_comm_error_count, bus_exception_count,
            server_message_count, server_no_response_count, server_nak_count, server_busy_count,
            bus_char_overrun_count, frame_gap_count]
