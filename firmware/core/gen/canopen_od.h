/* canopen_od.h - generated from protocol/registers.yaml by ringdot.codegen.canopen; do not edit.
 *
 * The object dictionary of the CAN beacon: identity constants and rd_od_find(), which
 * tells the SDO server (canopen_sdo.c) what an index:sub-index is and where its value
 * lives.
 */
#ifndef RD_GEN_CANOPEN_OD_H
#define RD_GEN_CANOPEN_OD_H

#include <stdint.h>

#define RD_CO_VENDOR_ID 0x00000052UL
#define RD_CO_PRODUCT_CODE 0x00000001UL
#define RD_CO_REVISION 0x00000001UL /* firmware major << 16 | minor */
#define RD_CO_DEVICE_NAME "ringdot beacon"
#define RD_CO_SW_VERSION "0.1"
#define RD_CO_HEARTBEAT_MS 1000u /* default of 0x1017 */
#define RD_CO_SDO_TIMEOUT_MS 1000u
#define RD_CO_OD_MAX_SIZE 24u /* bytes of the largest object */
#define RD_CO_HOLDING_BASE 0x2000u
#define RD_CO_INPUT_BASE 0x2200u

/* where an object's value lives */
enum { RD_OD_CONST = 0, RD_OD_HOLDING = 1, RD_OD_INPUT = 2, RD_OD_SPECIAL = 3 };
/* access bits: RD_OD_RO, RD_OD_WO, RD_OD_RW = read | write */
enum { RD_OD_RO = 1, RD_OD_WO = 2, RD_OD_RW = 3 };
/* objects the node computes (kind RD_OD_SPECIAL, arg) */
enum {
    RD_OD_SP_ERROR_REGISTER = 0,
    RD_OD_SP_DEVICE_NAME = 1,
    RD_OD_SP_SW_VERSION = 2,
    RD_OD_SP_EMCY_COBID = 3,
    RD_OD_SP_HEARTBEAT_TIME = 4,
    RD_OD_SP_LSS_SERIAL = 5,
    RD_OD_SP_SDO_RX_COBID = 6,
    RD_OD_SP_SDO_TX_COBID = 7,
    RD_OD_SP_NONCE = 8,
    RD_OD_SP_UNLOCK_RESPONSE = 9,
    RD_OD_SP_SET_KEY = 10
};
/* CiA 301 data types used */
enum {
    RD_OD_T_U8 = 0x05,
    RD_OD_T_U16 = 0x06,
    RD_OD_T_U32 = 0x07,
    RD_OD_T_STRING = 0x09,
    RD_OD_T_OCTETS = 0x0A,
    RD_OD_T_U48 = 0x19,
    RD_OD_T_U64 = 0x1B
};

typedef struct rd_od_entry {
    uint32_t arg;   /* constant value, register address or RD_OD_SP_* */
    uint8_t kind;   /* RD_OD_CONST .. RD_OD_SPECIAL */
    uint8_t access; /* RD_OD_RO, RD_OD_WO or RD_OD_RW */
    uint8_t size;   /* bytes (strings: the maximum) */
    uint8_t type;   /* RD_OD_T_* */
} rd_od_entry;

enum { RD_OD_NO_OBJECT = 0, RD_OD_FOUND = 1, RD_OD_NO_SUB = 2 };

/* Look up index:sub. RD_OD_FOUND fills *e; RD_OD_NO_SUB: the index exists, the sub-index
 * does not; RD_OD_NO_OBJECT: no such index. */
uint8_t rd_od_find(uint16_t index, uint8_t sub, rd_od_entry *e);

#endif
