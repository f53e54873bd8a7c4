/* canopen_od.c - generated from protocol/registers.yaml by ringdot.codegen.canopen; do not edit.
 *
 * One table row per object, sorted by index and sub-index: smaller than a switch on the
 * ATmega328P, whose flash is the scarce resource of the CAN variant.
 */
#include "canopen_od.h"

typedef struct rd_od_row {
    uint16_t index;
    uint8_t sub, kind, access, size, type;
    uint32_t arg;
} rd_od_row;

static const rd_od_row rd_od_rows[] = {
    /* device_type */
    {0x1000u, 0u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32, 0x0u},
    /* error_register */
    {0x1001u, 0u, RD_OD_SPECIAL, RD_OD_RO, 1u, RD_OD_T_U8, RD_OD_SP_ERROR_REGISTER},
    /* device_name */
    {0x1008u, 0u, RD_OD_SPECIAL, RD_OD_RO, 14u, RD_OD_T_STRING, RD_OD_SP_DEVICE_NAME},
    /* sw_version */
    {0x100Au, 0u, RD_OD_SPECIAL, RD_OD_RO, 3u, RD_OD_T_STRING, RD_OD_SP_SW_VERSION},
    /* emcy_cobid */
    {0x1014u, 0u, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32, RD_OD_SP_EMCY_COBID},
    /* heartbeat_time */
    {0x1017u, 0u, RD_OD_SPECIAL, RD_OD_RW, 2u, RD_OD_T_U16, RD_OD_SP_HEARTBEAT_TIME},
    /* identity_count */
    {0x1018u, 0u, RD_OD_CONST, RD_OD_RO, 1u, RD_OD_T_U8, 0x4u},
    /* vendor_id */
    {0x1018u, 1u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32, 0x52u},
    /* product_code */
    {0x1018u, 2u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32, 0x1u},
    /* revision */
    {0x1018u, 3u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32, 0x1u},
    /* lss_serial */
    {0x1018u, 4u, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32, RD_OD_SP_LSS_SERIAL},
    /* sdo_server_count */
    {0x1200u, 0u, RD_OD_CONST, RD_OD_RO, 1u, RD_OD_T_U8, 0x2u},
    /* sdo_rx_cobid */
    {0x1200u, 1u, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32, RD_OD_SP_SDO_RX_COBID},
    /* sdo_tx_cobid */
    {0x1200u, 2u, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32, RD_OD_SP_SDO_TX_COBID},
    /* beacon_id */
    {0x2000u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x0u},
    /* id_bits */
    {0x2001u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x1u},
    /* coding */
    {0x2002u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x2u},
    /* header */
    {0x2003u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x3u},
    /* led_keys */
    {0x2004u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x4u},
    /* symbol_period */
    {0x2005u, 0u, RD_OD_HOLDING, RD_OD_RW, 6u, RD_OD_T_U48, 0x5u},
    /* carrier_n */
    {0x2008u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x8u},
    /* hf_half_period */
    {0x2009u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x9u},
    /* fps_nominal */
    {0x200Au, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0xAu},
    /* osccal */
    {0x200Bu, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0xBu},
    /* unlock */
    {0x2100u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x100u},
    /* command */
    {0x2101u, 0u, RD_OD_HOLDING, RD_OD_WO, 2u, RD_OD_T_U16, 0x101u},
    /* identify_seconds */
    {0x2102u, 0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16, 0x102u},
    /* fw_version */
    {0x2200u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x0u},
    /* config_layout_version */
    {0x2201u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x1u},
    /* status */
    {0x2202u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x2u},
    /* app_status */
    {0x2203u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x3u},
    /* last_error */
    {0x2204u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x4u},
    /* config_seq */
    {0x2205u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x5u},
    /* config_slot */
    {0x2206u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x6u},
    /* unlock_remaining */
    {0x2207u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x7u},
    /* identify_remaining */
    {0x2208u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x8u},
    /* uptime */
    {0x2209u, 0u, RD_OD_INPUT, RD_OD_RO, 4u, RD_OD_T_U32, 0x9u},
    /* apply_count */
    {0x2219u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x19u},
    /* save_count */
    {0x221Au, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x1Au},
    /* reject_count */
    {0x221Bu, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x1Bu},
    /* serial */
    {0x2220u, 0u, RD_OD_INPUT, RD_OD_RO, 8u, RD_OD_T_U64, 0x20u},
    /* auth_attempts */
    {0x2224u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x24u},
    /* auth_failures */
    {0x2225u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x25u},
    /* lockout_remaining */
    {0x2226u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x26u},
    /* eeprom_wear */
    {0x2227u, 0u, RD_OD_INPUT, RD_OD_RO, 4u, RD_OD_T_U32, 0x27u},
    /* save_tokens */
    {0x2229u, 0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16, 0x29u},
    /* nonce */
    {0x2300u, 0u, RD_OD_SPECIAL, RD_OD_RO, 8u, RD_OD_T_OCTETS, RD_OD_SP_NONCE},
    /* unlock_response */
    {0x2301u, 0u, RD_OD_SPECIAL, RD_OD_WO, 8u, RD_OD_T_OCTETS, RD_OD_SP_UNLOCK_RESPONSE},
    /* set_key */
    {0x2302u, 0u, RD_OD_SPECIAL, RD_OD_WO, 24u, RD_OD_T_OCTETS, RD_OD_SP_SET_KEY},
};

uint8_t rd_od_find(uint16_t index, uint8_t sub, rd_od_entry *e) {
    uint8_t seen = RD_OD_NO_OBJECT;
    for (uint8_t i = 0; i < sizeof rd_od_rows / sizeof rd_od_rows[0]; i++) {
        const rd_od_row *r = &rd_od_rows[i];
        if (r->index != index)
            continue;
        seen = RD_OD_NO_SUB;
        if (r->sub == sub) {
            e->arg = r->arg;
            e->kind = r->kind;
            e->access = r->access;
            e->size = r->size;
            e->type = r->type;
            return RD_OD_FOUND;
        }
    }
    return seen;
}
