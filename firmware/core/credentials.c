/* credentials.c - serial, nonces, tag checks and lockout, see credentials.h. */
#include "credentials.h"

#include "siphash.h"

void rd_cred_factory_key(const uint8_t serial[RD_CRED_SERIAL_BYTES], uint8_t key[16]) {
    for (uint8_t i = 0; i < 16; i++)
        key[i] = serial[i & 7u];
}

static uint32_t backoff_s(uint16_t failures) {
    if (failures < RD_CRED_FREE_FAILURES)
        return 0;
    uint16_t e = (uint16_t)(failures - RD_CRED_FREE_FAILURES);
    return e >= 12u ? RD_CRED_MAX_BACKOFF_S : (uint32_t)1u << e; /* 2^12 s > an hour */
}

void rd_cred_init(rd_cred *c, const rd_port *port, const rd_store *store) {
    c->port = port;
    c->store = store;
    uint8_t blank = 1;
    for (uint8_t i = 0; i < RD_CRED_SERIAL_BYTES; i++) {
        uint16_t a = (uint16_t)(RD_CRED_SERIAL_EEPROM + i);
        c->serial[i] = a < port->eeprom_size ? port->eeprom_read(port->ctx, a) : 0xFFu;
        blank &= (uint8_t)(c->serial[i] == 0xFFu);
    }
    if (blank && port->read_serial)
        port->read_serial(port->ctx, c->serial);
    c->epoch = 0;
    c->count = 0;
    c->now_s = 0;
    c->attempts = 0;
    rd_nv_load(&c->nv_epoch, port, RD_CRED_NV_EPOCH);
    rd_nv_load(&c->nv_failures, port, RD_CRED_NV_FAILURES);
    /* a reset does not end a lockout: it starts again from boot */
    c->lockout_until_s = backoff_s(rd_cred_failures(c));
}

void rd_cred_tick(rd_cred *c, uint32_t now_s) {
    c->now_s = now_s;
}

uint16_t rd_cred_failures(const rd_cred *c) {
    uint32_t f = c->nv_failures.value;
    return f > 0xFFFFu ? 0xFFFFu : (uint16_t)f;
}

uint8_t rd_cred_locked_out(const rd_cred *c) {
    return (uint8_t)((int32_t)(c->lockout_until_s - c->now_s) > 0);
}

uint16_t rd_cred_lockout_remaining(const rd_cred *c) {
    return rd_cred_locked_out(c) ? (uint16_t)(c->lockout_until_s - c->now_s) : 0;
}

static void put32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

/* The epoch a nonce shows: the committed one, else the one the first check will commit (so a SCAN
 * writes nothing; a request never checked may be shown again after a reset, and replaying it
 * can only do what its sender asked). */
static uint32_t epoch_of(const rd_cred *c) {
    if (c->epoch)
        return c->epoch;
    uint32_t e = c->nv_epoch.value + 1u;
    return e ? e : 1u;
}

void rd_cred_nonce(rd_cred *c, uint8_t out[RD_CRED_NONCE_BYTES]) {
    put32(out, epoch_of(c));
    put32(out + 4, c->count);
}

/* Before the first check of a boot: persist the epoch, so no later boot shows these nonces again.
 */
static void commit_epoch(rd_cred *c) {
    if (c->epoch == 0) {
        c->epoch = epoch_of(c);
        rd_nv_store(&c->nv_epoch, c->port, c->epoch);
    }
}

static void sip_u32(rd_sip *s, uint32_t v) {
    for (uint8_t k = 24;; k = (uint8_t)(k - 8u)) {
        rd_sip_byte(s, (uint8_t)(v >> k));
        if (k == 0)
            break;
    }
}

/* MAC state after op || serial || nonce, under the beacon key or the factory key (serial twice) */
static void mac_start(rd_cred *c, rd_sip *s, uint8_t op) {
    if (c->store->key.set)
        rd_sip_init(s, c->store->key.key);
    else
        rd_sip_init2(s, c->serial, c->serial);
    rd_sip_byte(s, op);
    rd_sip_bytes(s, c->serial, RD_CRED_SERIAL_BYTES);
    sip_u32(s, epoch_of(c));
    sip_u32(s, c->count);
}

void rd_cred_keystream_xor(rd_cred *c, uint8_t i, uint8_t *buf) {
    rd_sip s;
    mac_start(c, &s, 'K');
    rd_sip_byte(&s, i);
    uint64_t m = rd_sip_final(&s);
    for (uint8_t k = 0; k < 8; k++)
        buf[k] ^= (uint8_t)(m >> (8u * k));
}

/* Counts a right or wrong answer (the count is persisted only when it changes). */
static uint8_t outcome(rd_cred *c, uint8_t right) {
    uint32_t f = right ? 0u : c->nv_failures.value + 1u;
    rd_nv_store(&c->nv_failures, c->port, f);
    c->lockout_until_s = c->now_s + backoff_s(rd_cred_failures(c));
    return right ? RD_CRED_OK : RD_CRED_WRONG;
}

uint8_t rd_cred_check(rd_cred *c, uint8_t op, const uint8_t *args, uint8_t n, const uint8_t *tag) {
    c->attempts++;
    if (rd_cred_locked_out(c))
        return RD_CRED_LOCKED_OUT;
    commit_epoch(c);
    rd_sip s;
    mac_start(c, &s, op);
    rd_sip_bytes(&s, args, n);
    uint64_t m = rd_sip_final(&s);
    c->count++;       /* this nonce is used up, right or wrong */
    uint8_t diff = 0; /* compare every byte: the time taken does not depend on the tag */
    for (uint8_t k = 0; k < RD_CRED_TAG_BYTES; k++)
        diff |= (uint8_t)(tag[k] ^ (uint8_t)(m >> (8u * k)));
    return outcome(c, diff == 0);
}

uint8_t rd_cred_check_factory(rd_cred *c, uint16_t value) {
    c->attempts++;
    if (rd_cred_locked_out(c))
        return RD_CRED_LOCKED_OUT;
    return outcome(c, !c->store->key.set && value == RD_UNLOCK_KEY);
}
