/* serial_ops.c - FC 65 operations addressed by serial number, see serial_ops.h. */
#include "serial_ops.h"

#include "regs.h"

#define SERIAL_LEN RD_CRED_SERIAL_BYTES

/* 1 if the first `bits` bits of p equal those of the serial */
static uint8_t prefix_matches(const rd_cred *c, const uint8_t *p, uint8_t bits) {
    for (uint8_t i = 0; i < SERIAL_LEN && bits; i++) {
        uint8_t n = bits < 8u ? bits : 8u;
        uint8_t mask = (uint8_t)(0xFF00u >> n);
        if ((p[i] ^ c->serial[i]) & mask)
            return 0;
        bits = (uint8_t)(bits - n);
    }
    return 1;
}

static uint16_t check_result(rd_regs *r, uint8_t c) {
    if (c == RD_CRED_LOCKED_OUT)
        return RD_MB_USER_EXCEPTION(rd_regs_reject(r, RD_ERR_LOCKED_OUT, RD_MB_EX_DEVICE_BUSY));
    return RD_MB_USER_EXCEPTION(rd_regs_reject(r, RD_ERR_BAD_KEY, RD_MB_EX_ILLEGAL_VALUE));
}

static uint16_t scan(rd_regs *r, uint8_t *pdu) {
    if (pdu[2] > 64u)
        return RD_MB_USER_EXCEPTION(RD_MB_EX_ILLEGAL_VALUE);
    if (!prefix_matches(&r->cred, pdu + 3, pdu[2]))
        return 0;
    for (uint8_t i = 0; i < SERIAL_LEN; i++)
        pdu[2 + i] = r->cred.serial[i];
    rd_cred_nonce(&r->cred, pdu + 2 + SERIAL_LEN);
    pdu[2 + SERIAL_LEN + RD_CRED_NONCE_BYTES] =
        (uint8_t)((r->store->key.set ? 1u : 0u) | (rd_cred_locked_out(&r->cred) ? 2u : 0u));
    return 3u + SERIAL_LEN + RD_CRED_NONCE_BYTES;
}

static uint16_t set_address(rd_regs *r, uint8_t *pdu) {
    uint8_t a = pdu[2 + SERIAL_LEN];
    if (a < RD_HR_MODBUS_ADDRESS_MIN || a > RD_HR_MODBUS_ADDRESS_MAX)
        return RD_MB_USER_EXCEPTION(rd_regs_reject(r, RD_ERR_RANGE, RD_MB_EX_ILLEGAL_VALUE));
    uint8_t c =
        rd_cred_check(&r->cred, RD_SOP_SET_ADDRESS, &pdu[2 + SERIAL_LEN], 1, &pdu[3 + SERIAL_LEN]);
    if (c != RD_CRED_OK)
        return check_result(r, c);
    /* the saved config with the new address (built in staged: the session ends), so an applied,
     * unsaved config stays unsaved */
    rd_store_read_newest(r->store, &r->staged);
    r->staged.modbus_address = a;
    uint8_t unsaved = r->unsaved;
    uint8_t e = rd_regs_persist(r, &r->staged, 0);
    if (e == 0) {
        r->unsaved = unsaved; /* only the address changed, in live and saved alike */
        r->live->modbus_address = a;
        r->mb->address = a; /* answers at the new address from the next request on */
    }
    rd_regs_end_session(r);
    if (e)
        return RD_MB_USER_EXCEPTION(e);
    return 2u + SERIAL_LEN + 1u;
}

/* The decrypted key is built in the request buffer behind the request (scratch, see
 * rd_mb_handler.user), not on the stack. */
#define KEY_SCRATCH 40u

static uint16_t set_key(rd_regs *r, uint8_t *pdu) {
    const uint8_t *enc = &pdu[2 + SERIAL_LEN];
    rd_store_key *k = (rd_store_key *)(void *)&pdu[KEY_SCRATCH]; /* bytes only: no alignment */
    k->set = 1;
    for (uint8_t i = 0; i < RD_STORE_KEY_BYTES; i++)
        k->key[i] = enc[i];
    for (uint8_t b = 0; b < 2; b++) /* with the nonce the tag is checked against */
        rd_cred_keystream_xor(&r->cred, b, &k->key[8u * b]);
    uint8_t c = rd_cred_check(&r->cred, RD_SOP_SET_KEY, enc, RD_STORE_KEY_BYTES,
                              &pdu[2 + SERIAL_LEN + RD_STORE_KEY_BYTES]);
    if (c != RD_CRED_OK)
        return check_result(r, c);
    rd_store_read_newest(r->store, &r->staged); /* work area: the session ends */
    uint8_t unsaved = r->unsaved;
    uint8_t e = rd_regs_persist(r, &r->staged, k);
    rd_regs_end_session(r);
    if (e)
        return RD_MB_USER_EXCEPTION(e);
    r->unsaved = unsaved; /* the saved config itself is unchanged */
    return 2u + SERIAL_LEN;
}

uint16_t rd_serial_ops(void *ctx, uint8_t *pdu, uint16_t dlen) {
    rd_regs *r = (rd_regs *)ctx;
    /* A frame of the wrong length is not answered: it may be another beacon's answer at the same
     * address (answers and requests of every sub-function differ in length), and answering it
     * would make beacons that share an address talk to each other. */
    if (dlen < 1)
        return 0;
    uint8_t sub = pdu[1];
    if (sub == RD_SOP_SCAN)
        return dlen == 2u + SERIAL_LEN ? scan(r, pdu) : 0;
    if (sub < RD_SOP_UNLOCK || sub > RD_SOP_SET_KEY)
        return RD_MB_USER_EXCEPTION(RD_MB_EX_ILLEGAL_FUNCTION);
    static const uint8_t args[] = {0, 1, RD_STORE_KEY_BYTES}; /* by sub - RD_SOP_UNLOCK */
    if (dlen != 1u + SERIAL_LEN + args[sub - RD_SOP_UNLOCK] + RD_CRED_TAG_BYTES)
        return 0;
    if (!prefix_matches(&r->cred, pdu + 2, 64))
        return 0; /* another beacon's serial: stay silent */
    if (sub == RD_SOP_SET_ADDRESS)
        return set_address(r, pdu);
    if (sub == RD_SOP_SET_KEY)
        return set_key(r, pdu);
    uint8_t c = rd_cred_check(&r->cred, RD_SOP_UNLOCK, 0, 0, &pdu[2 + SERIAL_LEN]);
    if (c != RD_CRED_OK)
        return check_result(r, c);
    rd_regs_start_session(r);
    return 2u + SERIAL_LEN;
}
