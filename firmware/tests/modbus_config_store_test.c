/* modbus_config_store_test.c - A/B config store: load rules, and an exhaustive power-cut test:
 * for several starting EEPROM states and new configs, cut the power after every single write of
 * a save (the cut write either completes or leaves a torn byte) and check that the next boot
 * loads exactly the old or exactly the new config, and the new one only once the save is done. */
#include "modbus_test.h"

static int same(const rd_config *a, const rd_config *b) {
    for (uint16_t i = 0; i < RD_CONFIG_WORDS; i++)
        if (rd_config_word(a, i) != rd_config_word(b, i))
            return 0;
    return 1;
}

/* The copy at `base` is byte-for-byte what the starting image held there. */
static int same_copy(const mt_port *p, uint16_t base, const uint8_t *start) {
    return memcmp(p->eeprom + base, start + base, RD_STORE_COPY_SIZE) == 0;
}

static rd_config config_variant(uint32_t k) {
    rd_config c;
    rd_config_defaults(&c);
    c.beacon_id = (uint16_t)(k * 37u + 1u);
    c.id_bits = (uint8_t)(1u + k % 16u);
    c.coding = (uint8_t)(k % 8u);
    c.header = (uint8_t)(k % 2u);
    c.led_keys = (uint8_t)(k % 3u);
    c.symbol_period = RD_HR_SYMBOL_PERIOD_MIN + (uint64_t)k * 0x123456789ull;
    c.carrier_n = (uint8_t)(1u + k % 200u);
    c.hf_half_period = (uint16_t)(8u + k * 5u);
    c.fps_nominal = (uint16_t)(100u + k * 7u);
    c.osccal = (uint16_t)(k % 3u == 0 ? 0xFFFFu : k % 256u);
    c.modbus_address = (uint8_t)(1u + k % 247u);
    static const uint16_t bauds[] = {96, 192, 384, 576, 1152};
    c.baud = bauds[k % 5u];
    c.parity = (uint8_t)(k % 3u);
    return c;
}

static void test_blank_and_basic(void) {
    mt_port p;
    mt_port_init(&p);
    rd_store s;
    rd_config c, d;
    rd_config_defaults(&d);
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_NONE);
    MT_CHECK(same(&c, &d));
    rd_config a = config_variant(3), b = config_variant(4);
    MT_EQ(rd_store_save(&s, &a), 0);
    MT_EQ(s.slot, RD_STORE_SLOT_A);
    MT_EQ(s.seq, 1);
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    MT_CHECK(same(&c, &a));
    MT_EQ(rd_store_save(&s, &b), 0);
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_B);
    MT_EQ(s.seq, 2);
    MT_CHECK(same(&c, &b));
    MT_EQ(rd_store_save(&s, &a), 0); /* overwrites A (the older) */
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    MT_EQ(s.seq, 3);
    MT_CHECK(same(&c, &a));
    /* saving what the newest copy already holds writes nothing (EEPROM wear) */
    uint32_t w0 = p.writes;
    MT_EQ(rd_store_save(&s, &a), 0);
    MT_EQ(p.writes, w0);
    MT_EQ(s.wrote, 0);
    MT_EQ(s.seq, 3);
    /* b again (B holds b, seq 2) rewrites only commit byte, sequence and CRC */
    MT_EQ(rd_store_save(&s, &b), 0); /* B := b, seq 4 */
    MT_CHECK(p.writes - w0 <= 6);
    MT_EQ(s.wrote, 1);
    MT_EQ(rd_store_save(&s, &a), 0); /* A := a, seq 5 */
    /* a new key is a change: saved with the config, loaded back, never part of rd_config */
    rd_store_key k = {1, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}};
    MT_EQ(rd_store_save_key(&s, &a, &k), 0); /* B := a + key, seq 6 */
    MT_EQ(s.wrote, 1);
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_B);
    MT_EQ(s.key.set, 1);
    MT_EQ(s.key.key[15], 16);
    MT_EQ(rd_store_save(&s, &b), 0); /* A := b, key kept, seq 7 */
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    MT_EQ(s.key.set, 1);
    MT_EQ(s.key.key[0], 1);
    MT_EQ(rd_store_save(&s, &a), 0); /* B := a, seq 8 */
    MT_EQ(rd_store_save(&s, &b), 0); /* A := b, seq 9 */
    MT_EQ(rd_store_save(&s, &a), 0); /* B := a, seq 10 */
    MT_EQ(rd_store_save(&s, &b), 0); /* A := b, seq 11 */
    MT_EQ(rd_store_save(&s, &a), 0); /* B := a, seq 12 */
    MT_EQ(rd_store_save(&s, &a), 0); /* unchanged */
    /* layout: commit byte, version, sequence big-endian, length, payload, CRC low byte first */
    uint16_t base = s.slot == RD_STORE_SLOT_A ? RD_STORE_COPY_A : RD_STORE_COPY_B;
    MT_EQ(p.eeprom[base], RD_STORE_COMMIT);
    MT_EQ(p.eeprom[base + 1], RD_CONFIG_LAYOUT_VERSION);
    MT_EQ(mt_be16(&p.eeprom[base + 2]), 12);
    MT_EQ(p.eeprom[base + 4], RD_STORE_PAYLOAD);
    MT_EQ(mt_be16(&p.eeprom[base + 5]), a.beacon_id);
    uint16_t crc = rd_crc16(&p.eeprom[base], 5 + RD_STORE_PAYLOAD);
    MT_EQ(p.eeprom[base + 5 + RD_STORE_PAYLOAD], crc & 0xFF);
    MT_EQ(p.eeprom[base + 6 + RD_STORE_PAYLOAD], crc >> 8);
}

static void test_load_rules(void) {
    mt_port p;
    mt_port_init(&p);
    rd_store s;
    rd_config c, a = config_variant(10), b = config_variant(11);
    rd_store_load(&s, &p.port, &c);
    rd_store_save(&s, &a); /* A seq 1 */
    rd_store_save(&s, &b); /* B seq 2 */
    /* a flipped payload bit in the newest copy: the older one loads */
    p.eeprom[RD_STORE_COPY_B + 9] ^= 0x10;
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    MT_CHECK(same(&c, &a));
    p.eeprom[RD_STORE_COPY_B + 9] ^= 0x10;
    /* a foreign layout version is ignored */
    p.eeprom[RD_STORE_COPY_B + 1] = RD_CONFIG_LAYOUT_VERSION + 1;
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    p.eeprom[RD_STORE_COPY_B + 1] = RD_CONFIG_LAYOUT_VERSION;
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_B);
    /* a copy whose CRC is right but a field is out of range is invalid */
    rd_config bad = b;
    bad.id_bits = 30;
    memcpy(p.eeprom + 512, p.eeprom + RD_STORE_COPY_B, RD_STORE_COPY_SIZE); /* keep B */
    {
        uint16_t base = RD_STORE_COPY_B;
        p.eeprom[base + 5 + 2 * RD_HR_ID_BITS + 1] = bad.id_bits;
        uint16_t crc = rd_crc16(&p.eeprom[base], 5 + RD_STORE_PAYLOAD);
        p.eeprom[base + 5 + RD_STORE_PAYLOAD] = (uint8_t)crc;
        p.eeprom[base + 6 + RD_STORE_PAYLOAD] = (uint8_t)(crc >> 8);
    }
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    memcpy(p.eeprom + RD_STORE_COPY_B, p.eeprom + 512, RD_STORE_COPY_SIZE);
    /* sequence numbers wrap: 0x0000 is newer than 0xFFFF */
    s.seq = 0xFFFE;
    s.slot = RD_STORE_SLOT_B;
    rd_store_save(&s, &a); /* A: 0xFFFF */
    rd_store_save(&s, &b); /* B: 0x0000 */
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_B);
    MT_EQ(s.seq, 0);
    MT_CHECK(same(&c, &b));
    /* an EEPROM that is too small: defaults, save fails */
    p.port.eeprom_size = RD_STORE_EEPROM_MIN - 1;
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_NONE);
    MT_EQ(rd_store_save(&s, &a), 1);
}

/* One starting state: EEPROM image `start` whose load gives `old`. Save `next` with a cut after
 * every write. Returns the number of writes of the uninterrupted save. */
static uint32_t powercut_sweep(const uint8_t *start, const rd_config *old, const rd_config *next,
                               int torn, uint32_t *outcomes_old, uint32_t *outcomes_new) {
    mt_port p;
    mt_port_init(&p);
    memcpy(p.eeprom, start, sizeof p.eeprom);
    rd_store s;
    rd_config c;
    rd_store_load(&s, &p.port, &c);
    MT_CHECK(same(&c, old));
    MT_EQ(rd_store_save(&s, next), 0);
    uint32_t total = p.writes;
    for (uint32_t n = 1; n <= total; n++) {
        mt_port_init(&p);
        memcpy(p.eeprom, start, sizeof p.eeprom);
        p.cut_after = n;
        p.torn = torn;
        rd_store_load(&s, &p.port, &c);
        uint16_t target = s.slot == RD_STORE_SLOT_A ? RD_STORE_COPY_B : RD_STORE_COPY_A;
        rd_store_save(&s, next); /* power is lost after write n */
        /* the invariant the design rests on: until the last write the target is uncommitted */
        if (n < total && torn != RD_STORE_COMMIT)
            MT_CHECK(p.eeprom[target] != RD_STORE_COMMIT || same_copy(&p, target, start));
        /* boot */
        mt_port q;
        mt_port_init(&q);
        memcpy(q.eeprom, p.eeprom, sizeof q.eeprom);
        rd_store t;
        rd_store_load(&t, &q.port, &c);
        int is_old = same(&c, old), is_new = same(&c, next);
        MT_CHECK(is_old || is_new);
        if (n < total)
            MT_CHECK(is_old || (torn == RD_STORE_COMMIT && is_new));
        if (n == total && torn < 0)
            MT_CHECK(is_new);
        *outcomes_old += (uint32_t)(is_old && !is_new);
        *outcomes_new += (uint32_t)is_new;
    }
    return total;
}

static void test_powercut_exhaustive(void) {
    uint32_t cases = 0, olds = 0, news = 0, max_writes = 0;
    const int torn_values[] = {-1, 0x00, 0xFF, RD_STORE_COMMIT, 0x5A};
    for (uint32_t start_kind = 0; start_kind < 4; start_kind++) {
        for (uint32_t k = 0; k < 24; k++) {
            /* build the starting EEPROM: blank, A only, A+B, B newest after wrap */
            mt_port p;
            mt_port_init(&p);
            rd_store s;
            rd_config c;
            rd_store_load(&s, &p.port, &c);
            if (start_kind == 3) {
                s.seq = 0xFFFE;
            }
            for (uint32_t i = 0; i < start_kind && i < 2; i++) {
                rd_config v = config_variant(k + 100 * i);
                rd_store_save(&s, &v);
            }
            if (start_kind == 3) {
                rd_config v = config_variant(k + 7);
                rd_store_save(&s, &v);
            }
            rd_config old;
            rd_store_load(&s, &p.port, &old);
            rd_config next = config_variant(k + 1000);
            if (k == 0)
                next = old; /* saving an unchanged config */
            for (unsigned t = 0; t < sizeof torn_values / sizeof torn_values[0]; t++) {
                uint32_t w = powercut_sweep(p.eeprom, &old, &next, torn_values[t], &olds, &news);
                cases += w;
                if (w > max_writes)
                    max_writes = w;
            }
        }
    }
    MT_CHECK(cases > 1000);
    MT_CHECK(max_writes <= RD_STORE_COPY_SIZE + 1u);
    printf(
        "modbus_config_store_test: %u power cuts, %u old, %u new, 0 corrupt, <= %u writes/save\n",
        (unsigned)cases, (unsigned)olds, (unsigned)news, (unsigned)max_writes);
}

/* A copy written by firmware 0.1 (payload without the key part) still loads, as "no key". */
static void test_loads_v1_copy(void) {
    mt_port p;
    mt_port_init(&p);
    rd_config a;
    rd_config_defaults(&a);
    a.beacon_id = 77;
    uint8_t *e = p.eeprom + RD_STORE_COPY_A;
    e[0] = RD_STORE_COMMIT;
    e[1] = RD_CONFIG_LAYOUT_VERSION;
    e[2] = 0;
    e[3] = 9;
    e[4] = RD_STORE_PAYLOAD_V1;
    for (uint16_t i = 0; i < RD_CONFIG_WORDS; i++) {
        e[5 + 2 * i] = (uint8_t)(rd_config_word(&a, i) >> 8);
        e[6 + 2 * i] = (uint8_t)rd_config_word(&a, i);
    }
    uint16_t crc = rd_crc16(e, 5 + RD_STORE_PAYLOAD_V1);
    e[5 + RD_STORE_PAYLOAD_V1] = (uint8_t)crc;
    e[6 + RD_STORE_PAYLOAD_V1] = (uint8_t)(crc >> 8);
    rd_store s;
    rd_config c;
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_A);
    MT_EQ(c.beacon_id, 77);
    MT_EQ(s.key.set, 0);
    MT_EQ(s.seq, 9);
    MT_EQ(rd_store_save(&s, &c), 0); /* the same content, rewritten in the current layout, B */
    MT_EQ(s.wrote, 1);
    MT_EQ(rd_store_load(&s, &p.port, &c), RD_STORE_SLOT_B);
    MT_EQ(c.beacon_id, 77);
    uint32_t w0 = p.writes;
    MT_EQ(rd_store_save(&s, &c), 0); /* now nothing to write */
    MT_EQ(p.writes, w0);
    MT_EQ(p.eeprom[RD_STORE_COPY_B + 4], RD_STORE_PAYLOAD);
}

int main(void) {
    test_blank_and_basic();
    test_loads_v1_copy();
    test_load_rules();
    test_powercut_exhaustive();
    MT_DONE("modbus_config_store_test");
}
