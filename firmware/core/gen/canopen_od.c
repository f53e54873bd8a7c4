/* canopen_od.c - generated from protocol/registers.yaml by ringdot.codegen.canopen; do not edit. */
#include "canopen_od.h"

static uint8_t put(rd_od_entry *e, uint32_t arg, uint8_t kind, uint8_t access, uint8_t size,
                   uint8_t type) {
    e->arg = arg;
    e->kind = kind;
    e->access = access;
    e->size = size;
    e->type = type;
    return RD_OD_FOUND;
}

uint8_t rd_od_find(uint16_t index, uint8_t sub, rd_od_entry *e) {
    switch (index) {
    case 0x1000u: /* device_type */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x0u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32);
    case 0x1001u: /* error_register */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_ERROR_REGISTER, RD_OD_SPECIAL, RD_OD_RO, 1u, RD_OD_T_U8);
    case 0x1008u: /* device_name */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_DEVICE_NAME, RD_OD_SPECIAL, RD_OD_RO, 14u, RD_OD_T_STRING);
    case 0x100Au: /* sw_version */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_SW_VERSION, RD_OD_SPECIAL, RD_OD_RO, 3u, RD_OD_T_STRING);
    case 0x1014u: /* emcy_cobid */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_EMCY_COBID, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32);
    case 0x1017u: /* heartbeat_time */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_HEARTBEAT_TIME, RD_OD_SPECIAL, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x1018u: /* Identity object */
        switch (sub) {
        case 0u: /* identity_count */
            return put(e, 0x4u, RD_OD_CONST, RD_OD_RO, 1u, RD_OD_T_U8);
        case 1u: /* vendor_id */
            return put(e, 0x52u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32);
        case 2u: /* product_code */
            return put(e, 0x1u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32);
        case 3u: /* revision */
            return put(e, 0x1u, RD_OD_CONST, RD_OD_RO, 4u, RD_OD_T_U32);
        case 4u: /* lss_serial */
            return put(e, RD_OD_SP_LSS_SERIAL, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32);
        default:
            return RD_OD_NO_SUB;
        }
    case 0x1200u: /* Server SDO parameter */
        switch (sub) {
        case 0u: /* sdo_server_count */
            return put(e, 0x2u, RD_OD_CONST, RD_OD_RO, 1u, RD_OD_T_U8);
        case 1u: /* sdo_rx_cobid */
            return put(e, RD_OD_SP_SDO_RX_COBID, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32);
        case 2u: /* sdo_tx_cobid */
            return put(e, RD_OD_SP_SDO_TX_COBID, RD_OD_SPECIAL, RD_OD_RO, 4u, RD_OD_T_U32);
        default:
            return RD_OD_NO_SUB;
        }
    case 0x2000u: /* beacon_id */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x0u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2001u: /* id_bits */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x1u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2002u: /* coding */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x2u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2003u: /* header */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x3u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2004u: /* led_keys */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x4u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2005u: /* symbol_period */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x5u, RD_OD_HOLDING, RD_OD_RW, 6u, RD_OD_T_U48);
    case 0x2008u: /* carrier_n */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x8u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2009u: /* hf_half_period */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x9u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x200Au: /* fps_nominal */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0xAu, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x200Bu: /* osccal */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0xBu, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2100u: /* unlock */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x100u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2101u: /* command */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x101u, RD_OD_HOLDING, RD_OD_WO, 2u, RD_OD_T_U16);
    case 0x2102u: /* identify_seconds */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x102u, RD_OD_HOLDING, RD_OD_RW, 2u, RD_OD_T_U16);
    case 0x2200u: /* fw_version */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x0u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2201u: /* config_layout_version */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x1u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2202u: /* status */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x2u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2203u: /* app_status */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x3u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2204u: /* last_error */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x4u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2205u: /* config_seq */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x5u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2206u: /* config_slot */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x6u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2207u: /* unlock_remaining */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x7u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2208u: /* identify_remaining */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x8u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2209u: /* uptime */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x9u, RD_OD_INPUT, RD_OD_RO, 4u, RD_OD_T_U32);
    case 0x2219u: /* apply_count */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x19u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x221Au: /* save_count */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x1Au, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x221Bu: /* reject_count */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x1Bu, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2220u: /* serial */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x20u, RD_OD_INPUT, RD_OD_RO, 8u, RD_OD_T_U64);
    case 0x2224u: /* auth_attempts */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x24u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2225u: /* auth_failures */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x25u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2226u: /* lockout_remaining */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x26u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2227u: /* eeprom_wear */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x27u, RD_OD_INPUT, RD_OD_RO, 4u, RD_OD_T_U32);
    case 0x2229u: /* save_tokens */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, 0x29u, RD_OD_INPUT, RD_OD_RO, 2u, RD_OD_T_U16);
    case 0x2300u: /* nonce */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_NONCE, RD_OD_SPECIAL, RD_OD_RO, 8u, RD_OD_T_OCTETS);
    case 0x2301u: /* unlock_response */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_UNLOCK_RESPONSE, RD_OD_SPECIAL, RD_OD_WO, 8u, RD_OD_T_OCTETS);
    case 0x2302u: /* set_key */
        if (sub != 0)
            return RD_OD_NO_SUB;
        return put(e, RD_OD_SP_SET_KEY, RD_OD_SPECIAL, RD_OD_WO, 24u, RD_OD_T_OCTETS);
    default:
        return RD_OD_NO_OBJECT;
    }
}
