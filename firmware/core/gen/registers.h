/* registers.h - generated from protocol/registers.yaml by ringdot.codegen.registers; do not edit.
 *
 * Register map of the ringdot beacon (SPEC.md §7): addresses, ranges, flags, the
 * persisted configuration rd_config and helpers that move it to and from its register
 * words.
 */
#ifndef RD_GEN_REGISTERS_H
#define RD_GEN_REGISTERS_H

#include <stdint.h>

#define RD_FW_VERSION_MAJOR 0u
#define RD_FW_VERSION_MINOR 1u
#define RD_FW_VERSION 1u /* major * 256 + minor */
#define RD_CONFIG_LAYOUT_VERSION 1u
#define RD_UNLOCK_KEY 0x5244u
#define RD_UNLOCK_TIMEOUT_S 60u
#define RD_REG_CLOCK_HZ 16000000UL /* tick rate of tick-valued registers */

/* coding */
enum {
    RD_CODING_OFF = 0,
    RD_CODING_STEADY = 1,
    RD_CODING_RUPSOOK = 2,
    RD_CODING_TUPSOOK = 3,
    RD_CODING_UPSOOK = 4,
    RD_CODING_UFSOOK = 5,
    RD_CODING_LOOKUP = 6,
    RD_CODING_SPB = 7
};
/* header */
enum { RD_HEADER_LONG = 0, RD_HEADER_SHORT = 1 };
/* led_keys */
enum { RD_KEYS_BOTH = 0, RD_KEYS_RING = 1, RD_KEYS_RING_DOT = 2 };
/* parity */
enum { RD_PARITY_NONE = 0, RD_PARITY_ODD = 1, RD_PARITY_EVEN = 2 };
/* baud */
enum {
    RD_BAUD_B9600 = 96,
    RD_BAUD_B19200 = 192,
    RD_BAUD_B38400 = 384,
    RD_BAUD_B57600 = 576,
    RD_BAUD_B115200 = 1152
};
/* command */
enum {
    RD_CMD_APPLY = 1,
    RD_CMD_SAVE = 2,
    RD_CMD_REBOOT = 3,
    RD_CMD_FACTORY_RESET = 4,
    RD_CMD_IDENTIFY = 5,
    RD_CMD_REVERT = 6,
    RD_CMD_FACTORY_RESET_ALL = 7,
    RD_CMD_REBOOT_TO_BOOTLOADER = 8
};
/* status */
enum {
    RD_STATUS_UNLOCKED = 1,
    RD_STATUS_STAGED_DIRTY = 2,
    RD_STATUS_FROM_EEPROM = 4,
    RD_STATUS_IDENTIFY = 8,
    RD_STATUS_LISTEN_ONLY = 16,
    RD_STATUS_KEY_SET = 32,
    RD_STATUS_UNSAVED = 64,
    RD_STATUS_LOCKED_OUT = 128
};
/* error */
enum {
    RD_ERR_NONE = 0,
    RD_ERR_RANGE = 1,
    RD_ERR_LOCKED = 2,
    RD_ERR_BAD_KEY = 3,
    RD_ERR_PARTIAL_WRITE = 4,
    RD_ERR_BAD_COMMAND = 5,
    RD_ERR_EEPROM = 6,
    RD_ERR_ADDRESS = 7,
    RD_ERR_LOCKED_OUT = 8,
    RD_ERR_RATE_LIMITED = 9,
    RD_ERR_PROGRAM = 256
};
/* program_error */
enum {
    RD_PERR_OK = 0,
    RD_PERR_CODING = 1,
    RD_PERR_BITS = 2,
    RD_PERR_ID = 3,
    RD_PERR_HEADER = 4,
    RD_PERR_SHORT_HEADER = 5,
    RD_PERR_LOOKUP_ID = 6,
    RD_PERR_KEYS = 7,
    RD_PERR_PERIOD_SMALL = 8,
    RD_PERR_PERIOD_LARGE = 9,
    RD_PERR_CARRIER = 10,
    RD_PERR_HF = 11
};

/* Register flags */
enum { RD_REG_F_READ = 1, RD_REG_F_WRITE = 2, RD_REG_F_UNLOCK = 4, RD_REG_F_PERSIST = 8 };

/* Holding registers (FC 03, 06, 16) */
/* beacon_id (u16, 1 word(s), unit -): Beacon identifier; must be < 2^id_bits and legal for the
 * coding (checked by apply) */
#define RD_HR_BEACON_ID 0x0000u
#define RD_HR_BEACON_ID_COUNT 1u
#define RD_HR_BEACON_ID_MIN 0u
#define RD_HR_BEACON_ID_MAX 65535u
#define RD_HR_BEACON_ID_DEFAULT 1u
/* id_bits (u16, 1 word(s), unit bit): Number of ID bits B, transmitted MSB first */
#define RD_HR_ID_BITS 0x0001u
#define RD_HR_ID_BITS_COUNT 1u
#define RD_HR_ID_BITS_MIN 1u
#define RD_HR_ID_BITS_MAX 16u
#define RD_HR_ID_BITS_DEFAULT 9u
/* coding (enum, 1 word(s), unit -): Transmission mode (SPEC §3): off, steady, rupsook, tupsook,
 * upsook, ufsook, lookup, spb */
#define RD_HR_CODING 0x0002u
#define RD_HR_CODING_COUNT 1u
#define RD_HR_CODING_MIN 0u
#define RD_HR_CODING_MAX 7u
#define RD_HR_CODING_DEFAULT 2u
/* header (enum, 1 word(s), unit -): RUPSOOK header: long LHHHL or short HHHL (short needs ID LSB =
 * 1) */
#define RD_HR_HEADER 0x0003u
#define RD_HR_HEADER_COUNT 1u
#define RD_HR_HEADER_MIN 0u
#define RD_HR_HEADER_MAX 1u
#define RD_HR_HEADER_DEFAULT 0u
/* led_keys (enum, 1 word(s), unit -): Mapping of logical levels to the ring and dot LEDs (SPEC §2)
 */
#define RD_HR_LED_KEYS 0x0004u
#define RD_HR_LED_KEYS_COUNT 1u
#define RD_HR_LED_KEYS_MIN 0u
#define RD_HR_LED_KEYS_MAX 2u
#define RD_HR_LED_KEYS_DEFAULT 2u
/* symbol_period (u48, 3 word(s), unit 2^-16 tick): Symbol period P, Q32.16 timer ticks (unsigned,
 * 2^-16 tick per count), 3 registers high word first; written whole */
#define RD_HR_SYMBOL_PERIOD 0x0005u
#define RD_HR_SYMBOL_PERIOD_COUNT 3u
#define RD_HR_SYMBOL_PERIOD_MIN 16777216UL
#define RD_HR_SYMBOL_PERIOD_MAX UINT64_C(281474976710655)
#define RD_HR_SYMBOL_PERIOD_DEFAULT 1484184006UL
/* carrier_n (u16, 1 word(s), unit -): Carrier multiple n (carrier n*f_CAM for
 * TUPSOOK/UPSOOK/UFSOOK; blink periods per symbol for Lookup) */
#define RD_HR_CARRIER_N 0x0008u
#define RD_HR_CARRIER_N_COUNT 1u
#define RD_HR_CARRIER_N_MIN 1u
#define RD_HR_CARRIER_N_MAX 255u
#define RD_HR_CARRIER_N_DEFAULT 4u
/* hf_half_period (u16, 1 word(s), unit tick): Half period H of the high-frequency (HF) square
 * wave, in timer ticks (400 = 25 us: 20 kHz) */
#define RD_HR_HF_HALF_PERIOD 0x0009u
#define RD_HR_HF_HALF_PERIOD_COUNT 1u
#define RD_HR_HF_HALF_PERIOD_MIN 8u
#define RD_HR_HF_HALF_PERIOD_MAX 65535u
#define RD_HR_HF_HALF_PERIOD_DEFAULT 400u
/* fps_nominal (u16, 1 word(s), unit 0.01 fps): Nominal camera frame rate the timing was designed
 * for, in hundredths of a frame per second (informative) */
#define RD_HR_FPS_NOMINAL 0x000Au
#define RD_HR_FPS_NOMINAL_COUNT 1u
#define RD_HR_FPS_NOMINAL_MIN 100u
#define RD_HR_FPS_NOMINAL_MAX 65535u
#define RD_HR_FPS_NOMINAL_DEFAULT 3000u
/* osccal (u16, 1 word(s), unit -): Internal RC oscillator trim written to OSCCAL at boot and on
 * apply; 65535 = keep the factory value */
#define RD_HR_OSCCAL 0x000Bu
#define RD_HR_OSCCAL_COUNT 1u
#define RD_HR_OSCCAL_MIN 0u
#define RD_HR_OSCCAL_MAX 255u
#define RD_HR_OSCCAL_DEFAULT 65535u
/* modbus_address (u16, 1 word(s), unit -): Modbus server address; takes effect after save + reboot
 */
#define RD_HR_MODBUS_ADDRESS 0x000Cu
#define RD_HR_MODBUS_ADDRESS_COUNT 1u
#define RD_HR_MODBUS_ADDRESS_MIN 1u
#define RD_HR_MODBUS_ADDRESS_MAX 247u
#define RD_HR_MODBUS_ADDRESS_DEFAULT 1u
/* baud (enum, 1 word(s), unit 100 Bd): Serial bit rate in units of 100 Bd (96, 192, 384, 576,
 * 1152); takes effect after save + reboot */
#define RD_HR_BAUD 0x000Du
#define RD_HR_BAUD_COUNT 1u
#define RD_HR_BAUD_MIN 96u
#define RD_HR_BAUD_MAX 1152u
#define RD_HR_BAUD_DEFAULT 192u
/* parity (enum, 1 word(s), unit -): Serial parity: 0 none (2 stop bits), 1 odd, 2 even (1 stop
 * bit); takes effect after save + reboot */
#define RD_HR_PARITY 0x000Eu
#define RD_HR_PARITY_COUNT 1u
#define RD_HR_PARITY_MIN 0u
#define RD_HR_PARITY_MAX 2u
#define RD_HR_PARITY_DEFAULT 2u
/* unlock (u16, 1 word(s), unit -): Write the factory unlock key (0x5244; only while no beacon key
 * is set, else unlock by challenge-response, FC 65) to unlock, 0 to lock; reads 1 while unlocked,
 * else 0 */
#define RD_HR_UNLOCK 0x0100u
#define RD_HR_UNLOCK_COUNT 1u
#define RD_HR_UNLOCK_MIN 0u
#define RD_HR_UNLOCK_MAX 65535u
#define RD_HR_UNLOCK_DEFAULT 0u
/* command (enum, 1 word(s), unit -): Write 1 apply, 2 save, 3 reboot, 4 factory_reset (keeps
 * address, baud, parity, key), 6 revert (live := saved), 7 factory_reset_all (also address and
 * key), 8 reboot_to_bootloader (hands the bus to the bootloader for a firmware update: STK500v1 at
 * boot.baud until done or 8 s idle; refused without a bootloader): these need the unlock; 5
 * identify (rate-limited while locked) */
#define RD_HR_COMMAND 0x0101u
#define RD_HR_COMMAND_COUNT 1u
#define RD_HR_COMMAND_MIN 1u
#define RD_HR_COMMAND_MAX 8u
#define RD_HR_COMMAND_DEFAULT 0u
/* identify_seconds (u16, 1 word(s), unit s): Duration of the identify pattern started by
 * command=identify (at most 60 s; while locked one identify per 600 s) */
#define RD_HR_IDENTIFY_SECONDS 0x0102u
#define RD_HR_IDENTIFY_SECONDS_COUNT 1u
#define RD_HR_IDENTIFY_SECONDS_MIN 1u
#define RD_HR_IDENTIFY_SECONDS_MAX 60u
#define RD_HR_IDENTIFY_SECONDS_DEFAULT 10u

/* Input registers (FC 04) */
/* fw_version (u16, 1 word(s), unit -): Firmware version, major * 256 + minor */
#define RD_IR_FW_VERSION 0x0000u
#define RD_IR_FW_VERSION_COUNT 1u
/* config_layout_version (u16, 1 word(s), unit -): Layout version of the persisted config block
 * (layout_version) */
#define RD_IR_CONFIG_LAYOUT_VERSION 0x0001u
#define RD_IR_CONFIG_LAYOUT_VERSION_COUNT 1u
/* status (u16, 1 word(s), unit bitfield): bit0 unlocked, bit1 staged config differs from live,
 * bit2 live config came from EEPROM (0: defaults), bit3 identify running, bit4 listen-only mode,
 * bit5 a beacon key is set, bit6 live config differs from the saved one, bit7 unlocking locked out
 */
#define RD_IR_STATUS 0x0002u
#define RD_IR_STATUS_COUNT 1u
/* app_status (u16, 1 word(s), unit bitfield): Application status bits set by the firmware
 * application (rd_comm_set_status) */
#define RD_IR_APP_STATUS 0x0003u
#define RD_IR_APP_STATUS_COUNT 1u
/* last_error (u16, 1 word(s), unit -): Last rejected write or command: 0 none, 1 value out of
 * range, 2 locked, 3 wrong unlock key or response, 4 partial multi-register write, 5 unknown
 * command, 6 EEPROM verify failed, 7 address not writable, 8 unlocking locked out, 9 rate limited,
 * 256+e rd_program_check error e */
#define RD_IR_LAST_ERROR 0x0004u
#define RD_IR_LAST_ERROR_COUNT 1u
/* config_seq (u16, 1 word(s), unit -): Sequence number (low 16 bits) of the stored config copy in
 * use or last saved */
#define RD_IR_CONFIG_SEQ 0x0005u
#define RD_IR_CONFIG_SEQ_COUNT 1u
/* config_slot (u16, 1 word(s), unit -): EEPROM copy the config came from or was last saved to: 0
 * none (defaults), 1 copy A, 2 copy B */
#define RD_IR_CONFIG_SLOT 0x0006u
#define RD_IR_CONFIG_SLOT_COUNT 1u
/* unlock_remaining (u16, 1 word(s), unit s): Seconds until the unlock lapses (0 when locked) */
#define RD_IR_UNLOCK_REMAINING 0x0007u
#define RD_IR_UNLOCK_REMAINING_COUNT 1u
/* identify_remaining (u16, 1 word(s), unit s): Seconds of identify pattern left (0 when not
 * identifying) */
#define RD_IR_IDENTIFY_REMAINING 0x0008u
#define RD_IR_IDENTIFY_REMAINING_COUNT 1u
/* uptime (u32, 2 word(s), unit s): Seconds since boot, 2 registers high word first */
#define RD_IR_UPTIME 0x0009u
#define RD_IR_UPTIME_COUNT 2u
/* bus_message_count (u16, 1 word(s), unit frame): Frames seen on the bus with a good CRC (any
 * address) */
#define RD_IR_BUS_MESSAGE_COUNT 0x0010u
#define RD_IR_BUS_MESSAGE_COUNT_COUNT 1u
/* bus_comm_error_count (u16, 1 word(s), unit frame): Frames with a CRC error or shorter than 4
 * bytes */
#define RD_IR_BUS_COMM_ERROR_COUNT 0x0011u
#define RD_IR_BUS_COMM_ERROR_COUNT_COUNT 1u
/* bus_exception_count (u16, 1 word(s), unit frame): Exception responses this server returned */
#define RD_IR_BUS_EXCEPTION_COUNT 0x0012u
#define RD_IR_BUS_EXCEPTION_COUNT_COUNT 1u
/* server_message_count (u16, 1 word(s), unit frame): Frames addressed to this server (own address
 * or broadcast) */
#define RD_IR_SERVER_MESSAGE_COUNT 0x0013u
#define RD_IR_SERVER_MESSAGE_COUNT_COUNT 1u
/* server_no_response_count (u16, 1 word(s), unit frame): Frames addressed to this server that got
 * no response (broadcasts, listen-only mode) */
#define RD_IR_SERVER_NO_RESPONSE_COUNT 0x0014u
#define RD_IR_SERVER_NO_RESPONSE_COUNT_COUNT 1u
/* server_nak_count (u16, 1 word(s), unit frame): Negative acknowledgements (always 0) */
#define RD_IR_SERVER_NAK_COUNT 0x0015u
#define RD_IR_SERVER_NAK_COUNT_COUNT 1u
/* server_busy_count (u16, 1 word(s), unit frame): Server busy responses (always 0) */
#define RD_IR_SERVER_BUSY_COUNT 0x0016u
#define RD_IR_SERVER_BUSY_COUNT_COUNT 1u
/* bus_char_overrun_count (u16, 1 word(s), unit frame): Frames dropped because they were longer
 * than 256 bytes */
#define RD_IR_BUS_CHAR_OVERRUN_COUNT 0x0017u
#define RD_IR_BUS_CHAR_OVERRUN_COUNT_COUNT 1u
/* frame_gap_count (u16, 1 word(s), unit frame): Frames discarded because of a silent gap longer
 * than t1.5 inside the frame */
#define RD_IR_FRAME_GAP_COUNT 0x0018u
#define RD_IR_FRAME_GAP_COUNT_COUNT 1u
/* apply_count (u16, 1 word(s), unit -): Successful apply commands since boot */
#define RD_IR_APPLY_COUNT 0x0019u
#define RD_IR_APPLY_COUNT_COUNT 1u
/* save_count (u16, 1 word(s), unit -): Successful save commands since boot */
#define RD_IR_SAVE_COUNT 0x001Au
#define RD_IR_SAVE_COUNT_COUNT 1u
/* reject_count (u16, 1 word(s), unit -): Rejected register writes or commands since boot (each
 * sets last_error) */
#define RD_IR_REJECT_COUNT 0x001Bu
#define RD_IR_REJECT_COUNT_COUNT 1u
/* serial (u64, 4 word(s), unit -): Unique serial number of this beacon (EEPROM bytes 1016..1023
 * written by the flasher, else the MCU's own), 4 registers high word first */
#define RD_IR_SERIAL 0x0020u
#define RD_IR_SERIAL_COUNT 4u
/* auth_attempts (u16, 1 word(s), unit -): Unlock attempts since boot (factory key, challenge
 * responses), right, wrong or refused */
#define RD_IR_AUTH_ATTEMPTS 0x0024u
#define RD_IR_AUTH_ATTEMPTS_COUNT 1u
/* auth_failures (u16, 1 word(s), unit -): Consecutive wrong unlock attempts (persisted; reset by a
 * right one); from 3 on each adds back-off */
#define RD_IR_AUTH_FAILURES 0x0025u
#define RD_IR_AUTH_FAILURES_COUNT 1u
/* lockout_remaining (u16, 1 word(s), unit s): Seconds until unlocking is accepted again (0: not
 * locked out) */
#define RD_IR_LOCKOUT_REMAINING 0x0026u
#define RD_IR_LOCKOUT_REMAINING_COUNT 1u
/* eeprom_wear (u32, 2 word(s), unit -): Saves that wrote the EEPROM config copies over the
 * beacon's life (persisted), 2 registers high word first */
#define RD_IR_EEPROM_WEAR 0x0027u
#define RD_IR_EEPROM_WEAR_COUNT 2u
/* save_tokens (u16, 1 word(s), unit -): Saves accepted now before the rate limit (one more every
 * 30 s, at most 8) */
#define RD_IR_SAVE_TOKENS 0x0029u
#define RD_IR_SAVE_TOKENS_COUNT 1u

/* Size of the persisted block: holding 0 .. RD_CONFIG_WORDS-1 */
#define RD_CONFIG_WORDS 15u
/* Input registers are below this address */
#define RD_IR_END 42u

typedef struct rd_config {
    /* -: Beacon identifier; must be < 2^id_bits and legal for the coding (checked by apply) */
    uint16_t beacon_id;
    /* bit: Number of ID bits B, transmitted MSB first */
    uint8_t id_bits;
    /* -: Transmission mode (SPEC §3): off, steady, rupsook, tupsook, upsook, ufsook, lookup, spb */
    uint8_t coding;
    /* -: RUPSOOK header: long LHHHL or short HHHL (short needs ID LSB = 1) */
    uint8_t header;
    /* -: Mapping of logical levels to the ring and dot LEDs (SPEC §2) */
    uint8_t led_keys;
    /* 2^-16 tick: Symbol period P, Q32.16 timer ticks (unsigned, 2^-16 tick per count), 3
     * registers high word first; written whole */
    uint64_t symbol_period;
    /* -: Carrier multiple n (carrier n*f_CAM for TUPSOOK/UPSOOK/UFSOOK; blink periods per symbol
     * for Lookup) */
    uint8_t carrier_n;
    /* tick: Half period H of the high-frequency (HF) square wave, in timer ticks (400 = 25 us: 20
     * kHz) */
    uint16_t hf_half_period;
    /* 0.01 fps: Nominal camera frame rate the timing was designed for, in hundredths of a frame
     * per second (informative) */
    uint16_t fps_nominal;
    /* -: Internal RC oscillator trim written to OSCCAL at boot and on apply; 65535 = keep the
     * factory value */
    uint16_t osccal;
    /* -: Modbus server address; takes effect after save + reboot */
    uint8_t modbus_address;
    /* 100 Bd: Serial bit rate in units of 100 Bd (96, 192, 384, 576, 1152); takes effect after
     * save + reboot */
    uint16_t baud;
    /* -: Serial parity: 0 none (2 stop bits), 1 odd, 2 even (1 stop bit); takes effect after save
     * + reboot */
    uint8_t parity;
} rd_config;

/* Factory defaults. */
static inline void rd_config_defaults(rd_config *c) {
    c->beacon_id = 1u;
    c->id_bits = 9u;
    c->coding = 2u;
    c->header = 0u;
    c->led_keys = 2u;
    c->symbol_period = 1484184006UL;
    c->carrier_n = 4u;
    c->hf_half_period = 400u;
    c->fps_nominal = 3000u;
    c->osccal = 65535u;
    c->modbus_address = 1u;
    c->baud = 192u;
    c->parity = 2u;
}

/* Flags (RD_REG_F_*) of holding address `addr`; 0 when the address is not mapped. */
uint8_t rd_hr_flags(uint16_t addr);

/* 1 if input register `addr` is mapped, else 0. */
uint8_t rd_ir_mapped(uint16_t addr);

/* Start address of the holding value containing `addr` (addr if unmapped). */
uint16_t rd_hr_start(uint16_t addr);

/* Number of registers of the holding value starting at `addr` (1 if unmapped). */
uint8_t rd_hr_count(uint16_t addr);

/* Register word `addr` (< RD_CONFIG_WORDS) of a config; multi-word: high first. */
uint16_t rd_config_word(const rd_config *c, uint16_t addr);

/* Store word `w` at config register `addr`. No range check: narrower fields keep
 * the low bits; check with rd_hr_value_ok() on the value's start address. */
void rd_config_set_word(rd_config *c, uint16_t addr, uint16_t w);

/* 1 if value `v` is accepted by holding register `addr` (range, enum, extra values),
 * else 0. Multi-word values: start address and whole value. Unmapped/read-only: 0. */
uint8_t rd_hr_value_ok(uint16_t addr, uint64_t v);

/* Value of config register (start address) `addr` widened to 64 bits. */
uint64_t rd_config_value(const rd_config *c, uint16_t addr);

/* 1 if every field of a (loaded or staged) config is inside its register range. */
uint8_t rd_config_fields_ok(const rd_config *c);

#endif
