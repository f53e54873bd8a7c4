/* modbus_security_test.c - credentials, FC 65 serial operations, lockout, save rate limit and
 * EEPROM wear (SPEC.md §8.7), with exact exception codes. Host build. */
#include "modbus_test.h"
#include "serial_ops.h"
#include "siphash.h"

static const uint8_t serial_a[8] = {0x52, 0x44, 0x00, 0x00, 0x12, 0x34, 0x56, 0x78};
static const uint8_t serial_b[8] = {0x52, 0x44, 0x00, 0x00, 0x12, 0x34, 0xD6, 0x78};

static uint8_t factory_a[16], factory_b[16];

static void put_serial(mt_bench *b, const uint8_t *s) {
    memcpy(b->p.eeprom + RD_CRED_SERIAL_EEPROM, s, 8);
}

static void bench_with_serial(mt_bench *b, const uint8_t *s) {
    mt_port_init(&b->p);
    put_serial(b, s);
    b->now = 1000;
    mt_boot(b);
    b->events |= rd_comm_poll(&b->c, b->now);
}

/* FC 65 request (PDU data after the function code) to `slave`; returns the response length. */
static uint16_t fc65(mt_bench *b, uint8_t slave, const uint8_t *data, uint16_t n) {
    uint8_t f[64] = {slave, RD_MB_FC_RINGDOT};
    memcpy(f + 2, data, n);
    return mt_req(b, f, (uint16_t)(2 + n));
}

/* SCAN with the whole serial: the nonce into nonce[8]; returns the flags byte or -exception. */
static int scan_nonce(mt_bench *b, const uint8_t *serial, uint8_t *nonce) {
    uint8_t d[10] = {RD_SOP_SCAN, 64};
    memcpy(d + 2, serial, 8);
    if (fc65(b, 1, d, 10) == 0)
        return -1000;
    if (b->p.tx[1] & 0x80)
        return -(int)b->p.tx[2];
    memcpy(nonce, b->p.tx + 11, 8);
    return b->p.tx[19];
}

static void tag_of(const uint8_t *key, uint8_t op, const uint8_t *serial, const uint8_t *nonce,
                   const uint8_t *args, uint8_t n, uint8_t *tag) {
    rd_sip s;
    rd_sip_init(&s, key);
    rd_sip_byte(&s, op);
    rd_sip_bytes(&s, serial, 8);
    rd_sip_bytes(&s, nonce, 8);
    rd_sip_bytes(&s, args, n);
    uint64_t m = rd_sip_final(&s);
    for (int k = 0; k < 8; k++)
        tag[k] = (uint8_t)(m >> (8 * k));
}

/* UNLOCK with the right tag for `key` (wrong if `corrupt`); returns 0, -exception or -1000. */
static long unlock_with(mt_bench *b, const uint8_t *key, const uint8_t *serial, int corrupt) {
    uint8_t nonce[8];
    int fl = scan_nonce(b, serial, nonce);
    if (fl < 0)
        return fl;
    uint8_t d[17] = {RD_SOP_UNLOCK};
    memcpy(d + 1, serial, 8);
    tag_of(key, RD_SOP_UNLOCK, serial, nonce, 0, 0, d + 9);
    if (corrupt)
        d[16] ^= 1;
    if (fc65(b, 1, d, 17) == 0)
        return -1000;
    return (b->p.tx[1] & 0x80) ? -(long)b->p.tx[2] : 0;
}

/* SET_KEY from `old` to `new_key` */
static long set_key(mt_bench *b, const uint8_t *old, const uint8_t *serial, const uint8_t *nk) {
    uint8_t nonce[8];
    if (scan_nonce(b, serial, nonce) < 0)
        return -1000;
    uint8_t d[33] = {RD_SOP_SET_KEY};
    memcpy(d + 1, serial, 8);
    for (uint8_t blk = 0; blk < 2; blk++) {
        uint8_t ks[8], i = blk;
        tag_of(old, 'K', serial, nonce, &i, 1, ks);
        for (int k = 0; k < 8; k++)
            d[9 + 8 * blk + k] = (uint8_t)(nk[8 * blk + k] ^ ks[k]);
    }
    uint8_t tag[8];
    tag_of(old, RD_SOP_SET_KEY, serial, nonce, d + 9, 16, tag);
    uint8_t f[64] = {1, RD_MB_FC_RINGDOT};
    memcpy(f + 2, d, 25);
    memcpy(f + 27, tag, 8);
    if (mt_req(b, f, 35) == 0)
        return -1000;
    return (b->p.tx[1] & 0x80) ? -(long)b->p.tx[2] : 0;
}

static void test_siphash_reference_vectors(void) {
    /* SipHash paper, appendix A: key 00..0f; messages 00..(n-1) */
    uint8_t key[16], msg[64];
    for (int i = 0; i < 16; i++)
        key[i] = (uint8_t)i;
    for (int i = 0; i < 64; i++)
        msg[i] = (uint8_t)i;
    rd_sip s;
    rd_sip_init(&s, key);
    MT_EQ(rd_sip_final(&s), UINT64_C(0x726fdb47dd0e0e31));
    rd_sip_init(&s, key);
    rd_sip_bytes(&s, msg, 15);
    MT_EQ(rd_sip_final(&s), UINT64_C(0xa129ca6149be45e5));
    rd_sip_init(&s, key);
    rd_sip_bytes(&s, msg, 63);
    MT_EQ(rd_sip_final(&s), UINT64_C(0x958a324ceb064572));
    /* the host's tag for the factory key (host/tests/test_beacon_credentials.py checks the same) */
    uint8_t nonce[8] = {0, 0, 0, 1, 0, 0, 0, 0}, tag[8];
    tag_of(factory_a, RD_SOP_UNLOCK, serial_a, nonce, 0, 0, tag);
    uint64_t t = 0;
    for (int k = 7; k >= 0; k--)
        t = (t << 8) | tag[k];
    printf("modbus_security_test: factory unlock tag for serial 5244000012345678, nonce "
           "0000000100000000: %016" PRIx64 "\n",
           t);
}

static void test_serial_and_scan(void) {
    mt_bench b;
    bench_with_serial(&b, serial_a);
    for (int w = 0; w < 4; w++)
        MT_EQ(mt_read(&b, 1, 4, (uint16_t)(RD_IR_SERIAL + w)), mt_be16(serial_a + 2 * w));
    /* scan with prefixes: match answers [serial, nonce, flags], mismatch is silent */
    uint8_t d[10] = {RD_SOP_SCAN, 0};
    MT_EQ(fc65(&b, 1, d, 10), 2 + 1 + 8 + 8 + 1 + 2);
    MT_CHECK(memcmp(b.p.tx + 3, serial_a, 8) == 0);
    const uint8_t nonce1[8] = {0, 0, 0, 1, 0, 0, 0, 0}; /* epoch 1 (first boot), count 0 */
    MT_CHECK(memcmp(b.p.tx + 11, nonce1, 8) == 0);
    MT_EQ(b.p.tx[19], 0); /* no key, not locked out */
    memcpy(d + 2, serial_b, 8);
    d[1] = 48; /* serial_b differs from serial_a in bit 48 */
    MT_EQ(fc65(&b, 1, d, 10), 22);
    d[1] = 49;
    MT_EQ(fc65(&b, 1, d, 10), 0);
    d[1] = 64;
    MT_EQ(fc65(&b, 1, d, 10), 0);
    d[1] = 65;
    MT_EQ(fc65(&b, 1, d, 10), 5);
    const uint8_t e03[] = {1, 0xC1, 3};
    MT_CHECK(mt_response_is(&b, e03, 3));
    uint8_t bad_sub[10] = {9, 0};
    MT_EQ(fc65(&b, 1, bad_sub, 10), 5);
    const uint8_t e01[] = {1, 0xC1, 1};
    MT_CHECK(mt_response_is(&b, e01, 3));
    /* wrong lengths are not answered: each is what another beacon's answer looks like (here:
     * an UNLOCK answer, a SCAN answer) */
    uint8_t short_unlock[9] = {RD_SOP_UNLOCK};
    MT_EQ(fc65(&b, 1, short_unlock, 9), 0);
    uint8_t scan_answer[18] = {RD_SOP_SCAN};
    MT_EQ(fc65(&b, 1, scan_answer, 18), 0);
    /* broadcast: silent and without effect */
    d[1] = 0;
    MT_EQ(fc65(&b, 0, d, 10), 0);
    /* no serial in EEPROM: the port's own (AVR: signature row) */
    mt_bench c;
    mt_port_init(&c.p);
    c.now = 1000;
    mt_boot(&c);
    for (int w = 0; w < 4; w++)
        MT_EQ(mt_read(&c, 1, 4, (uint16_t)(RD_IR_SERIAL + w)), 0xFFFF);
}

static void test_unlock_by_challenge(void) {
    mt_bench b;
    bench_with_serial(&b, serial_a);
    MT_EQ(unlock_with(&b, factory_a, serial_a, 0), 0);
    const uint8_t ok[] = {1,   RD_MB_FC_RINGDOT, RD_SOP_UNLOCK, 0x52, 0x44, 0, 0, 0x12, 0x34, 0x56,
                          0x78};
    MT_CHECK(mt_response_is(&b, ok, sizeof ok));
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 1);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 42), 0);
    /* a recorded response is worthless: the nonce moved on */
    uint8_t nonce[8];
    scan_nonce(&b, serial_a, nonce);
    MT_EQ(nonce[7], 1);
    /* another beacon's serial: that beacon answers, this one stays silent and unlocked state is
     * untouched */
    uint8_t d[17] = {RD_SOP_UNLOCK};
    memcpy(d + 1, serial_b, 8);
    MT_EQ(fc65(&b, 1, d, 17), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_ATTEMPTS), 1);
    /* the nonce epoch is persisted: after a reset nonces do not repeat */
    mt_boot(&b);
    scan_nonce(&b, serial_a, nonce);
    const uint8_t nonce2[8] = {0, 0, 0, 2, 0, 0, 0, 0};
    MT_CHECK(memcmp(nonce, nonce2, 8) == 0);
}

/* Wrong answers: exception 03, then back-off 2^(n-3) s, persisted across a reset; the attempts
 * an attacker gets per hour are counted. */
static void test_lockout(void) {
    mt_bench b;
    bench_with_serial(&b, serial_a);
    for (int i = 0; i < 3; i++) {
        MT_EQ(unlock_with(&b, factory_a, serial_a, 1), -3);
        MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_BAD_KEY);
    }
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_FAILURES), 3);
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_LOCKED_OUT);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LOCKOUT_REMAINING), 1);
    /* during the lockout even the right answer (and the factory value) is refused: 06 */
    MT_EQ(unlock_with(&b, factory_a, serial_a, 0), -6);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_LOCKED_OUT);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), -6);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_ATTEMPTS), 5);
    /* a reset does not help: the lockout starts again from boot */
    mt_boot(&b);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_FAILURES), 3);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), -6);
    /* brute force for an hour, one guess every 100 ms */
    bench_with_serial(&b, serial_a);
    uint32_t tried = 0, evaluated = 0, writes0 = 0;
    for (uint32_t t = 0; t < 36000; t++) {
        b.now += 100000 - 5000; /* mt_xfer adds 5 ms */
        long r = unlock_with(&b, factory_a, serial_a, 1);
        tried++;
        if (r == -3)
            evaluated++;
        else
            MT_EQ(r, -6);
        if (t == 10)
            writes0 = b.p.writes;
    }
    printf("modbus_security_test: brute force, 1 h at %u guesses/h: %u evaluated, %u refused; "
           "%u EEPROM byte writes after the first 10\n",
           (unsigned)tried, (unsigned)evaluated, (unsigned)(tried - evaluated),
           (unsigned)(b.p.writes - writes0));
    MT_CHECK(evaluated <= 16);
    MT_CHECK(evaluated >= 12);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_ATTEMPTS), tried % 65536u);
    /* the right answer after the back-off resets the count */
    for (int s = 0; s < 3600; s++)
        mt_poll(&b, 1000000);
    MT_EQ(unlock_with(&b, factory_a, serial_a, 0), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_FAILURES), 0);
}

/* A beacon key: set once with the factory key, then the factory key and value are refused; the
 * key is never readable; factory_reset keeps it, factory_reset_all clears it. */
static void test_beacon_key(void) {
    mt_bench b;
    bench_with_serial(&b, serial_a);
    uint8_t k1[16], k2[16];
    for (int i = 0; i < 16; i++)
        k1[i] = (uint8_t)(0xA0 + i), k2[i] = (uint8_t)(0x30 + 7 * i);
    MT_EQ(set_key(&b, factory_a, serial_a, k1), 0);
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_KEY_SET);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), -3);
    MT_EQ(unlock_with(&b, factory_a, serial_a, 1), -3); /* counts as a failure */
    MT_EQ(unlock_with(&b, k1, serial_a, 0), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_AUTH_FAILURES), 0);
    /* never readable: no holding or input register word equals a key word */
    for (uint16_t a = 0; a < 300; a++) {
        long h = mt_read(&b, 1, 3, a), in = mt_read(&b, 1, 4, a);
        for (int w = 0; w < 8; w++) {
            long kw = (k1[2 * w] << 8) | k1[2 * w + 1];
            MT_CHECK(h != kw && in != kw);
        }
    }
    /* survives a reboot; the old key cannot set a new one, the current one can */
    mt_boot(&b);
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_KEY_SET);
    MT_EQ(set_key(&b, factory_a, serial_a, k2), -3);
    MT_EQ(set_key(&b, k1, serial_a, k2), 0);
    MT_EQ(unlock_with(&b, k1, serial_a, 0), -3);
    MT_EQ(unlock_with(&b, k2, serial_a, 0), 0);
    /* factory reset needs the unlock and keeps the key */
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_FACTORY_RESET), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_FACTORY_RESET), -1);
    MT_EQ(unlock_with(&b, k2, serial_a, 0), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_FACTORY_RESET_ALL), 0);
    mt_boot(&b);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_KEY_SET, 0);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
}

/* SET_ADDRESS by serial: two beacons share address 1; only the one with the serial moves. */
static void test_set_address_by_serial(void) {
    mt_bench a, c;
    bench_with_serial(&a, serial_a);
    bench_with_serial(&c, serial_b);
    uint8_t nonce[8];
    MT_EQ(scan_nonce(&c, serial_b, nonce), 0);
    uint8_t d[18] = {RD_SOP_SET_ADDRESS};
    memcpy(d + 1, serial_b, 8);
    d[9] = 7;
    tag_of(factory_b, RD_SOP_SET_ADDRESS, serial_b, nonce, d + 9, 1, d + 10);
    MT_EQ(fc65(&a, 1, d, 18), 0); /* the same frame reaches both */
    MT_EQ(fc65(&c, 1, d, 18), 2 + 1 + 8 + 1 + 2);
    MT_EQ(c.c.mb.address, 7);
    MT_EQ(a.c.mb.address, 1);
    MT_EQ(mt_read(&c, 1, 3, 0), -1000);
    MT_EQ(mt_read(&c, 7, 3, RD_HR_MODBUS_ADDRESS), 7);
    mt_boot(&c); /* saved */
    MT_EQ(c.live.modbus_address, 7);
    /* replaying the same frame: the nonce has moved on, 03 */
    MT_EQ(fc65(&c, 7, d, 18), 5);
    MT_EQ(c.p.tx[2], 3);
    /* out of range: 03 before any key check */
    d[9] = 0;
    MT_EQ(fc65(&c, 7, d, 18), 5);
    MT_EQ(c.p.tx[2], 3);
    MT_EQ(mt_read(&c, 7, 4, RD_IR_LAST_ERROR), RD_ERR_RANGE);
}

/* Saves: no change, no write; at most RD_SAVE_BURST, then one per RD_SAVE_REFILL_S; the wear
 * counter persists. */
static void test_save_rate_and_wear(void) {
    mt_bench b;
    mt_bench_init(&b);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    uint32_t w0 = b.p.writes;
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0); /* the defaults: a first copy */
    MT_CHECK(b.p.writes > w0);
    for (int i = 0; i < 20; i++) { /* unchanged: free, nothing written */
        MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
        w0 = b.p.writes;
        MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0);
        MT_EQ(b.p.writes, w0);
    }
    MT_EQ(mt_read(&b, 1, 4, RD_IR_SAVE_TOKENS), RD_SAVE_BURST - 1);
    int accepted = 1;
    for (int i = 0; i < 20; i++) {
        MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
        MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, (uint16_t)(100 + i)), 0);
        long r = mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE);
        if (r == 0)
            accepted++;
        else {
            MT_EQ(r, -6);
            MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_RATE_LIMITED);
        }
    }
    MT_EQ(accepted, RD_SAVE_BURST);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_EEPROM_WEAR + 1), RD_SAVE_BURST);
    for (unsigned s = 0; s < RD_SAVE_REFILL_S; s++)
        mt_poll(&b, 1000000);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_SAVE_TOKENS), 1);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 200), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0);
    mt_boot(&b);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_EEPROM_WEAR), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_EEPROM_WEAR + 1), RD_SAVE_BURST + 1);
    MT_EQ(b.live.beacon_id, 200);
}

/* Power cut at every EEPROM write of a SET_KEY: afterwards the old key or the new key unlocks,
 * never neither (the key lives in the A/B config copies). */
static void test_set_key_powercut(void) {
    uint8_t k1[16];
    for (int i = 0; i < 16; i++)
        k1[i] = (uint8_t)(0x11 * i);
    unsigned olds = 0, news = 0;
    for (uint32_t n = 1; n < 80; n++) {
        mt_bench b;
        bench_with_serial(&b, serial_a);
        uint8_t nonce[8];
        scan_nonce(&b, serial_a, nonce); /* draws the epoch: its writes come first */
        b.p.writes = 0;
        b.p.cut_after = n;
        (void)set_key(&b, factory_a, serial_a, k1);
        int cut = b.p.dead;
        b.p.dead = 0;
        b.p.cut_after = 0;
        mt_boot(&b);
        long o = unlock_with(&b, factory_a, serial_a, 0);
        if (o == 0)
            olds++;
        else {
            MT_EQ(unlock_with(&b, k1, serial_a, 0), 0);
            news++;
        }
        if (!cut)
            break;
    }
    MT_CHECK(olds > 10);
    MT_CHECK(news >= 1);
}

int main(void) {
    rd_cred_factory_key(serial_a, factory_a);
    rd_cred_factory_key(serial_b, factory_b);
    test_siphash_reference_vectors();
    test_serial_and_scan();
    test_unlock_by_challenge();
    test_lockout();
    test_beacon_key();
    test_set_address_by_serial();
    test_save_rate_and_wear();
    test_set_key_powercut();
    MT_DONE("modbus_security_test");
}
