/* registers.c - generated from protocol/registers.yaml by ringdot.codegen.registers; do not edit.
 *
 * Register map helpers declared in registers.h (SPEC.md §7).
 */
#include "registers.h"

/* Flags (RD_REG_F_*) of holding address `addr`; 0 when the address is not mapped. */
uint8_t rd_hr_flags(uint16_t addr) {
    if (addr <= 14u)
        return 15u;
    if (addr == 256u || addr == 258u)
        return 3u;
    if (addr == 257u)
        return 2u;
    return 0;
}

/* 1 if input register `addr` is mapped, else 0. */
uint8_t rd_ir_mapped(uint16_t addr) {
    return (uint8_t)(addr <= 10u || (addr >= 16u && addr <= 27u) || (addr >= 32u && addr <= 41u));
}

/* Start address of the holding value containing `addr` (addr if unmapped). */
uint16_t rd_hr_start(uint16_t addr) {
    if (addr >= 5u && addr < 8u)
        return 5u;
    return addr;
}

/* Number of registers of the holding value starting at `addr` (1 if unmapped). */
uint8_t rd_hr_count(uint16_t addr) {
    if (addr == 5u)
        return 3u;
    return 1;
}

/* Register word `addr` (< RD_CONFIG_WORDS) of a config; multi-word: high first. */
uint16_t rd_config_word(const rd_config *c, uint16_t addr) {
    switch (addr) {
    case 0u:
        return (uint16_t)c->beacon_id;
    case 1u:
        return (uint16_t)c->id_bits;
    case 2u:
        return (uint16_t)c->coding;
    case 3u:
        return (uint16_t)c->header;
    case 4u:
        return (uint16_t)c->led_keys;
    case 5u:
        return (uint16_t)(c->symbol_period >> 32);
    case 6u:
        return (uint16_t)(c->symbol_period >> 16);
    case 7u:
        return (uint16_t)c->symbol_period;
    case 8u:
        return (uint16_t)c->carrier_n;
    case 9u:
        return (uint16_t)c->hf_half_period;
    case 10u:
        return (uint16_t)c->fps_nominal;
    case 11u:
        return (uint16_t)c->osccal;
    case 12u:
        return (uint16_t)c->modbus_address;
    case 13u:
        return (uint16_t)c->baud;
    case 14u:
        return (uint16_t)c->parity;
    default:
        return 0;
    }
}

/* Store word `w` at config register `addr`. No range check: narrower fields keep
 * the low bits; check with rd_hr_value_ok() on the value's start address. */
void rd_config_set_word(rd_config *c, uint16_t addr, uint16_t w) {
    switch (addr) {
    case 0u:
        c->beacon_id = (uint16_t)w;
        break;
    case 1u:
        c->id_bits = (uint8_t)w;
        break;
    case 2u:
        c->coding = (uint8_t)w;
        break;
    case 3u:
        c->header = (uint8_t)w;
        break;
    case 4u:
        c->led_keys = (uint8_t)w;
        break;
    case 5u:
        c->symbol_period = (c->symbol_period & ~(UINT64_C(0xFFFF) << 32)) | ((uint64_t)w << 32);
        break;
    case 6u:
        c->symbol_period = (c->symbol_period & ~(UINT64_C(0xFFFF) << 16)) | ((uint64_t)w << 16);
        break;
    case 7u:
        c->symbol_period = (c->symbol_period & ~UINT64_C(0xFFFF)) | (uint64_t)w;
        break;
    case 8u:
        c->carrier_n = (uint8_t)w;
        break;
    case 9u:
        c->hf_half_period = (uint16_t)w;
        break;
    case 10u:
        c->fps_nominal = (uint16_t)w;
        break;
    case 11u:
        c->osccal = (uint16_t)w;
        break;
    case 12u:
        c->modbus_address = (uint8_t)w;
        break;
    case 13u:
        c->baud = (uint16_t)w;
        break;
    case 14u:
        c->parity = (uint8_t)w;
        break;
    default:
        break;
    }
}

/* 1 if value `v` is accepted by holding register `addr` (range, enum, extra values),
 * else 0. Multi-word values: start address and whole value. Unmapped/read-only: 0. */
uint8_t rd_hr_value_ok(uint16_t addr, uint64_t v) {
    switch (addr) {
    case RD_HR_BEACON_ID:
        return (uint8_t)(1);
    case RD_HR_ID_BITS:
        return (uint8_t)(v >= 1u && v <= 16u);
    case RD_HR_CODING:
        return (uint8_t)(v <= 7u);
    case RD_HR_HEADER:
        return (uint8_t)(v <= 1u);
    case RD_HR_LED_KEYS:
        return (uint8_t)(v <= 2u);
    case RD_HR_SYMBOL_PERIOD:
        return (uint8_t)(v >= 16777216UL);
    case RD_HR_CARRIER_N:
        return (uint8_t)(v >= 1u && v <= 255u);
    case RD_HR_HF_HALF_PERIOD:
        return (uint8_t)(v >= 8u);
    case RD_HR_FPS_NOMINAL:
        return (uint8_t)(v >= 100u);
    case RD_HR_OSCCAL:
        return (uint8_t)((v <= 255u) || v == 65535u);
    case RD_HR_MODBUS_ADDRESS:
        return (uint8_t)(v >= 1u && v <= 247u);
    case RD_HR_BAUD:
        return (uint8_t)(v == 96u || v == 192u || v == 384u || v == 576u || v == 1152u);
    case RD_HR_PARITY:
        return (uint8_t)(v <= 2u);
    case RD_HR_UNLOCK:
        return (uint8_t)(1);
    case RD_HR_COMMAND:
        return (uint8_t)(v >= 1u && v <= 8u);
    case RD_HR_IDENTIFY_SECONDS:
        return (uint8_t)(v >= 1u && v <= 60u);
    default:
        return 0;
    }
}

/* Value of config register (start address) `addr` widened to 64 bits. */
uint64_t rd_config_value(const rd_config *c, uint16_t addr) {
    switch (addr) {
    case RD_HR_BEACON_ID:
        return c->beacon_id;
    case RD_HR_ID_BITS:
        return c->id_bits;
    case RD_HR_CODING:
        return c->coding;
    case RD_HR_HEADER:
        return c->header;
    case RD_HR_LED_KEYS:
        return c->led_keys;
    case RD_HR_SYMBOL_PERIOD:
        return c->symbol_period;
    case RD_HR_CARRIER_N:
        return c->carrier_n;
    case RD_HR_HF_HALF_PERIOD:
        return c->hf_half_period;
    case RD_HR_FPS_NOMINAL:
        return c->fps_nominal;
    case RD_HR_OSCCAL:
        return c->osccal;
    case RD_HR_MODBUS_ADDRESS:
        return c->modbus_address;
    case RD_HR_BAUD:
        return c->baud;
    case RD_HR_PARITY:
        return c->parity;
    default:
        return 0;
    }
}

/* 1 if every field of a (loaded or staged) config is inside its register range. */
uint8_t rd_config_fields_ok(const rd_config *c) {
    if (!rd_hr_value_ok(RD_HR_BEACON_ID, c->beacon_id))
        return 0;
    if (!rd_hr_value_ok(RD_HR_ID_BITS, c->id_bits))
        return 0;
    if (!rd_hr_value_ok(RD_HR_CODING, c->coding))
        return 0;
    if (!rd_hr_value_ok(RD_HR_HEADER, c->header))
        return 0;
    if (!rd_hr_value_ok(RD_HR_LED_KEYS, c->led_keys))
        return 0;
    if (!rd_hr_value_ok(RD_HR_SYMBOL_PERIOD, c->symbol_period))
        return 0;
    if (!rd_hr_value_ok(RD_HR_CARRIER_N, c->carrier_n))
        return 0;
    if (!rd_hr_value_ok(RD_HR_HF_HALF_PERIOD, c->hf_half_period))
        return 0;
    if (!rd_hr_value_ok(RD_HR_FPS_NOMINAL, c->fps_nominal))
        return 0;
    if (!rd_hr_value_ok(RD_HR_OSCCAL, c->osccal))
        return 0;
    if (!rd_hr_value_ok(RD_HR_MODBUS_ADDRESS, c->modbus_address))
        return 0;
    if (!rd_hr_value_ok(RD_HR_BAUD, c->baud))
        return 0;
    if (!rd_hr_value_ok(RD_HR_PARITY, c->parity))
        return 0;
    return 1;
}
