/* canopen_objects.c - values of the object dictionary: registers through rd_regs (the same
 * staging, unlock, ranges and commands as the Modbus variant), identity, heartbeat and the
 * credentials objects (canopen.h). Values are little-endian, as CANopen sends them; a register
 * value of n words is the n-word number the Modbus registers hold high word first.
 */
#include "canopen.h"

#include "serial_ops.h"

/* Modbus exception of rd_regs -> SDO abort code */
static uint32_t abort_of(uint8_t exception) {
    switch (exception) {
    case 0:
        return 0;
    case RD_MB_EX_ILLEGAL_FUNCTION: /* locked */
    case RD_MB_EX_DEVICE_BUSY:      /* locked out, rate limited */
        return RD_SDO_ABORT_STATE;
    case RD_MB_EX_ILLEGAL_ADDRESS:
        return RD_SDO_ABORT_READ_ONLY;
    case RD_MB_EX_ILLEGAL_VALUE:
        return RD_SDO_ABORT_VALUE;
    case RD_MB_EX_DEVICE_FAILURE:
        return RD_SDO_ABORT_STORE;
    default:
        return RD_SDO_ABORT_GENERAL;
    }
}

static void put_le(uint8_t *out, uint32_t v, uint8_t n) {
    for (uint8_t i = 0; i < n; i++)
        out[i] = (uint8_t)(v >> (8u * i));
}

static uint8_t copy_string(uint8_t *out, const char *s) {
    uint8_t n = 0;
    while (s[n]) {
        out[n] = (uint8_t)s[n];
        n++;
    }
    return n;
}

uint32_t rd_co_read_object(rd_co *c, const rd_od_entry *e, uint8_t *out, uint8_t *len) {
    *len = e->size;
    if (e->kind == RD_OD_CONST) {
        put_le(out, e->arg, e->size);
        return 0;
    }
    if (e->kind == RD_OD_HOLDING || e->kind == RD_OD_INPUT) {
        uint8_t words = (uint8_t)(e->size / 2u), be[8];
        uint8_t x = rd_regs_read(&c->regs, e->kind == RD_OD_HOLDING ? RD_MB_HOLDING : RD_MB_INPUT,
                                 (uint16_t)e->arg, words, be);
        if (x)
            return abort_of(x);
        for (uint8_t i = 0; i < e->size; i++) /* big-endian words -> little-endian number */
            out[i] = be[e->size - 1u - i];
        return 0;
    }
    switch (e->arg) {
    case RD_OD_SP_ERROR_REGISTER:
        out[0] = c->error_register;
        return 0;
    case RD_OD_SP_DEVICE_NAME:
        *len = copy_string(out, RD_CO_DEVICE_NAME);
        return 0;
    case RD_OD_SP_SW_VERSION:
        *len = copy_string(out, RD_CO_SW_VERSION);
        return 0;
    case RD_OD_SP_EMCY_COBID:
        put_le(out, RD_CO_COB_EMCY + c->node_id, 4);
        return 0;
    case RD_OD_SP_HEARTBEAT_TIME:
        put_le(out, c->heartbeat_ms, 2);
        return 0;
    case RD_OD_SP_LSS_SERIAL:
        for (uint8_t i = 0; i < 4; i++)
            out[i] = c->regs.cred.serial[7u - i];
        return 0;
    case RD_OD_SP_SDO_RX_COBID:
        put_le(out, RD_CO_COB_SDO_RX + c->node_id, 4);
        return 0;
    case RD_OD_SP_SDO_TX_COBID:
        put_le(out, RD_CO_COB_SDO_TX + c->node_id, 4);
        return 0;
    case RD_OD_SP_NONCE:
        rd_cred_nonce(&c->regs.cred, out);
        return 0;
    default:
        return RD_SDO_ABORT_WRITE_ONLY;
    }
}

/* A refused change of the configuration reports an EMCY; an accepted apply/save clears it. */
static void report(rd_co *c, uint16_t reject_count_before, uint16_t apply_save_before) {
    rd_regs *r = &c->regs;
    if (r->reject_count != reject_count_before) {
        if (r->last_error >= RD_ERR_PROGRAM)
            rd_co_emcy(c, RD_EMCY_DATA_SET, r->last_error);
        else if (r->last_error == RD_ERR_EEPROM)
            rd_co_emcy(c, RD_EMCY_HARDWARE, r->last_error);
    } else if ((uint16_t)(r->apply_count + r->save_count) != apply_save_before &&
               c->error_register && !c->config_invalid)
        rd_co_emcy(c, RD_EMCY_NONE, 0);
}

static uint32_t check_result(rd_regs *r, uint8_t result) {
    if (result == RD_CRED_LOCKED_OUT)
        return abort_of(rd_regs_reject(r, RD_ERR_LOCKED_OUT, RD_MB_EX_DEVICE_BUSY));
    return abort_of(rd_regs_reject(r, RD_ERR_BAD_KEY, RD_MB_EX_ILLEGAL_VALUE));
}

/* 0x2302: key ^ key stream (16) || tag (8), the arguments of FC 65 SET_KEY (serial_ops.h). */
static uint32_t set_key(rd_co *c, const uint8_t *data) {
    rd_regs *r = &c->regs;
    rd_store_key k;
    k.set = 1;
    for (uint8_t i = 0; i < RD_STORE_KEY_BYTES; i++)
        k.key[i] = data[i];
    for (uint8_t b = 0; b < 2; b++) /* with the nonce the tag is checked against */
        rd_cred_keystream_xor(&r->cred, b, &k.key[8u * b]);
    uint8_t res = rd_cred_check(&r->cred, RD_SOP_SET_KEY, data, RD_STORE_KEY_BYTES,
                                data + RD_STORE_KEY_BYTES);
    if (res != RD_CRED_OK)
        return check_result(r, res);
    rd_store_read_newest(r->store, &r->staged); /* work area: the session ends */
    uint8_t unsaved = r->unsaved;
    uint8_t x = rd_regs_persist(r, &r->staged, &k);
    rd_regs_end_session(r);
    if (x)
        return abort_of(x);
    r->unsaved = unsaved; /* the saved config itself is unchanged */
    return 0;
}

uint32_t rd_co_write_object(rd_co *c, const rd_od_entry *e, const uint8_t *data, uint8_t len) {
    rd_regs *r = &c->regs;
    uint16_t rejects = r->reject_count, applies = (uint16_t)(r->apply_count + r->save_count);
    uint32_t code = 0;
    if (e->kind == RD_OD_HOLDING) {
        uint8_t be[8];
        for (uint8_t i = 0; i < len; i++)
            be[i] = data[len - 1u - i];
        code = abort_of(rd_regs_write(r, (uint16_t)e->arg, (uint16_t)(len / 2u), be));
    } else if (e->arg == RD_OD_SP_HEARTBEAT_TIME) {
        c->heartbeat_ms = (uint16_t)(data[0] | (data[1] << 8));
        c->next_heartbeat_us = c->now_us + (uint32_t)c->heartbeat_ms * 1000u;
    } else if (e->arg == RD_OD_SP_UNLOCK_RESPONSE) {
        uint8_t res = rd_cred_check(&r->cred, RD_SOP_UNLOCK, 0, 0, data);
        if (res == RD_CRED_OK)
            rd_regs_start_session(r);
        else
            code = check_result(r, res);
    } else if (e->arg == RD_OD_SP_SET_KEY)
        code = set_key(c, data);
    else
        code = RD_SDO_ABORT_READ_ONLY;
    report(c, rejects, applies);
    return code;
}
