/* core_app.c - the application over its real commissioning code with an in-memory port: boot,
 * program switches at packet boundaries on both channels at the same tick (apply over Modbus at
 * random instants), identify (2 Hz for N s, then back at a boundary), invalid saved configs,
 * reboot. The driver below does what a port does: fires edges in time order, each channel asking
 * for its next edge right after the previous one fired, polls every 100 us, and delivers UART bytes
 * with 19200 Bd character timing. */
#include <string.h>

#include "app.h"
#include "config_store.h"
#include "core_edges.h"
#include "core_test.h"
#include "crc16.h"

#define TICKS_PER_US 16u
#define POLL_TICKS 1600u /* 100 us */

typedef struct drv {
    rd_port port;
    rd_app app;
    uint8_t eeprom[1024];
    uint64_t now;          /* ticks */
    uint64_t next_tick[2]; /* pending edge per channel, 64-bit */
    uint8_t next_level[2];
    uint32_t last32[2];
    uint64_t last64[2];
    /* edges fetched ahead of the pending one (the AVR port keeps one prefetched edge) */
    int depth[2];
    uint64_t ahead_tick[2][4];
    uint8_t ahead_level[2][4];
    int ahead_n[2];
    /* HF runs as the AVR port takes them (rd_app_take_hf_run): toggles left, H, last level */
    int use_runs;
    uint16_t run_left[2], run_half[2];
    uint8_t run_level[2];
    uint8_t level[2];
    rd_rows rows; /* merged level changes */
    uint8_t rx_byte[512];
    uint64_t rx_tick[512];
    int rx_n, rx_i;
    uint64_t next_poll;
    uint8_t tx[512];
    int tx_n;
    int reboots;
    uint64_t pending_at; /* first tick at which app.pending was seen set (0: never) */
} drv;

static uint8_t port_read(void *ctx, uint16_t a) {
    return ((drv *)ctx)->eeprom[a];
}
static void port_write(void *ctx, uint16_t a, uint8_t v) {
    ((drv *)ctx)->eeprom[a] = v;
}
static void port_send(void *ctx, const uint8_t *d, uint16_t n) {
    drv *s = (drv *)ctx;
    for (uint16_t i = 0; i < n && s->tx_n < (int)sizeof s->tx; i++)
        s->tx[s->tx_n++] = d[i];
}
static void port_reboot(void *ctx) {
    ((drv *)ctx)->reboots++;
}

static void fetch_one(drv *s, uint8_t ch) {
    rd_edge e;
    if (s->run_left[ch]) { /* the next toggle of the run, without the core */
        s->run_left[ch]--;
        s->run_level[ch] ^= 1u;
        e.tick = s->last32[ch] + s->run_half[ch];
        e.level = s->run_level[ch];
    } else {
        e = rd_app_next_edge(&s->app, ch);
        if (s->use_runs) {
            s->run_left[ch] = rd_app_take_hf_run(&s->app, ch, &s->run_half[ch]);
            s->run_level[ch] = e.level;
        }
    }
    s->last64[ch] += (uint32_t)(e.tick - s->last32[ch]);
    s->last32[ch] = e.tick;
    s->ahead_tick[ch][s->ahead_n[ch]] = s->last64[ch];
    s->ahead_level[ch][s->ahead_n[ch]] = e.level;
    s->ahead_n[ch]++;
}

/* Makes the next queued edge the pending one and refills the queue to the channel's depth. */
static void fetch(drv *s, uint8_t ch) {
    while (s->ahead_n[ch] < s->depth[ch] + 1)
        fetch_one(s, ch);
    s->next_tick[ch] = s->ahead_tick[ch][0];
    s->next_level[ch] = s->ahead_level[ch][0];
    for (int i = 1; i < s->ahead_n[ch]; i++) {
        s->ahead_tick[ch][i - 1] = s->ahead_tick[ch][i];
        s->ahead_level[ch][i - 1] = s->ahead_level[ch][i];
    }
    s->ahead_n[ch]--;
    while (s->ahead_n[ch] < s->depth[ch])
        fetch_one(s, ch);
}

static void boot(drv *s) {
    s->port.ctx = s;
    s->port.eeprom_size = sizeof s->eeprom;
    s->port.eeprom_read = port_read;
    s->port.eeprom_write = port_write;
    s->port.uart_send = port_send;
    s->port.reboot = port_reboot;
    s->port.tick_hz = 16000000;
    rd_app_init(&s->app, &s->port);
    s->now = 0;
    s->next_tick[0] = s->next_tick[1] = 0;
    s->last32[0] = s->last32[1] = 0;
    s->last64[0] = s->last64[1] = 0;
    s->ahead_n[0] = s->ahead_n[1] = 0;
    fetch(s, 0);
    fetch(s, 1);
    s->next_poll = 0;
}

static void drv_init(drv *s) {
    memset(s, 0, sizeof *s);
    memset(s->eeprom, 0xFF, sizeof s->eeprom);
}

/* Runs until tick `end` (exclusive). */
static void run_until(drv *s, uint64_t end) {
    for (;;) {
        uint64_t te = s->next_tick[0] < s->next_tick[1] ? s->next_tick[0] : s->next_tick[1];
        uint64_t tr = s->rx_i < s->rx_n ? s->rx_tick[s->rx_i] : UINT64_MAX;
        uint64_t t = te;
        if (s->next_poll < t)
            t = s->next_poll;
        if (tr < t)
            t = tr;
        if (t >= end)
            break;
        s->now = t;
        if (t == te) { /* all edges at this tick, then one row if anything changed */
            uint8_t old0 = s->level[0], old1 = s->level[1];
            for (uint8_t ch = 0; ch < 2; ch++)
                if (s->next_tick[ch] == t) {
                    s->level[ch] = s->next_level[ch];
                    fetch(s, ch);
                }
            if (s->rows.n == 0 || s->level[0] != old0 || s->level[1] != old1)
                rows_push(&s->rows, t, s->level[0], s->level[1]);
        } else if (t == tr) {
            rd_app_rx(&s->app, s->rx_byte[s->rx_i], (uint32_t)(t / TICKS_PER_US));
            s->rx_i++;
        } else {
            rd_app_poll(&s->app, (uint32_t)(t / TICKS_PER_US));
            if (s->app.pending && !s->pending_at)
                s->pending_at = t;
            s->next_poll += POLL_TICKS;
        }
    }
    s->now = end;
}

/* Queues a frame (CRC appended) starting at tick `at`, one 11-bit character per 573 us. */
static uint64_t send_frame(drv *s, const uint8_t *pdu, int n, uint64_t at) {
    uint8_t f[300];
    memcpy(f, pdu, (size_t)n);
    uint16_t crc = rd_crc16(f, (uint16_t)n);
    f[n] = (uint8_t)crc;
    f[n + 1] = (uint8_t)(crc >> 8);
    uint64_t char_ticks = 11ull * 16000000ull / 19200ull;
    for (int i = 0; i < n + 2; i++) {
        at += char_ticks;
        s->rx_byte[s->rx_n] = f[i];
        s->rx_tick[s->rx_n] = at;
        s->rx_n++;
    }
    return at;
}

static uint64_t write_reg(drv *s, uint16_t reg, uint16_t v, uint64_t at) {
    uint8_t pdu[6] = {1, 6, (uint8_t)(reg >> 8), (uint8_t)reg, (uint8_t)(v >> 8), (uint8_t)v};
    return send_frame(s, pdu, 6, at) + 80000; /* 5 ms pause: more than t3.5 */
}

/* Unlock, write the whole config block, apply. Returns the tick after the apply frame. */
static uint64_t apply_config(drv *s, const rd_config *c, uint64_t at) {
    at = write_reg(s, RD_HR_UNLOCK, RD_UNLOCK_KEY, at);
    uint8_t pdu[7 + 2 * RD_CONFIG_WORDS];
    pdu[0] = 1;
    pdu[1] = 16;
    pdu[2] = 0;
    pdu[3] = 0;
    pdu[4] = 0;
    pdu[5] = RD_CONFIG_WORDS;
    pdu[6] = 2 * RD_CONFIG_WORDS;
    for (uint16_t a = 0; a < RD_CONFIG_WORDS; a++) {
        uint16_t w = rd_config_word(c, a);
        pdu[7 + 2 * a] = (uint8_t)(w >> 8);
        pdu[8 + 2 * a] = (uint8_t)w;
    }
    at = send_frame(s, pdu, (int)sizeof pdu, at) + 80000;
    return write_reg(s, RD_HR_COMMAND, RD_CMD_APPLY, at);
}

static uint64_t packet_ticks_q16(const rd_program *p) {
    return ((uint64_t)p->pk_tick << 16) | p->pk_frac;
}

/* Appends to `out` the rows of program p started at tick `base`, for ticks in [base, end), dropping
 * rows that do not change the levels. */
static void append_program(rd_rows *out, const rd_program *p, uint64_t base, uint64_t end) {
    rd_rows ref = {0};
    uint64_t packets = ((end - base) << 16) / packet_ticks_q16(p) + 2;
    generate_rows(p, packets, &ref);
    for (size_t j = 0; j < ref.n && ref.v[j].tick + base < end; j++) {
        const rd_row *last = out->n ? &out->v[out->n - 1] : NULL;
        if (!last || last->ring != ref.v[j].ring || last->dot != ref.v[j].dot)
            rows_push(out, ref.v[j].tick + base, ref.v[j].ring, ref.v[j].dot);
    }
    free(ref.v);
}

/* have[0 .. rows before `end`) equal want exactly. */
static int rows_same(const rd_rows *have, const rd_rows *want, uint64_t end, const char *what) {
    size_t n = 0;
    while (n < have->n && have->v[n].tick < end)
        n++;
    size_t m = n < want->n ? n : want->n;
    for (size_t i = 0; i < m; i++)
        if (have->v[i].tick != want->v[i].tick || have->v[i].ring != want->v[i].ring ||
            have->v[i].dot != want->v[i].dot) {
            if (what)
                fprintf(stderr, "%s: row %zu: %llu %u %u, expected %llu %u %u\n", what, i,
                        (unsigned long long)have->v[i].tick, have->v[i].ring, have->v[i].dot,
                        (unsigned long long)want->v[i].tick, want->v[i].ring, want->v[i].dot);
            return 0;
        }
    if (n != want->n) {
        if (what)
            fprintf(stderr, "%s: %zu rows, expected %zu\n", what, n, want->n);
        return 0;
    }
    return 1;
}

/* The rows are program a from 0, then program b from tick B, up to `end`. */
static int switched_at(const rd_rows *have, const rd_program *a, const rd_program *b, uint64_t B,
                       uint64_t end, const char *what) {
    rd_rows want = {0};
    append_program(&want, a, 0, B);
    append_program(&want, b, B, end);
    int ok = rows_same(have, &want, end, what);
    free(want.v);
    return ok;
}

static int rows_match(const rd_rows *have, const rd_program *p, uint64_t end, const char *what) {
    rd_rows want = {0};
    append_program(&want, p, 0, end);
    int ok = rows_same(have, &want, end, what);
    free(want.v);
    return ok;
}

static void test_boot_defaults(void) {
    drv *s = calloc(1, sizeof *s);
    drv_init(s);
    boot(s);
    rd_config d;
    rd_config_defaults(&d);
    rd_program p;
    CHECK(rd_program_build(&p, &d) == 0);
    uint64_t end = (packet_ticks_q16(&p) * 5) >> 16;
    run_until(s, end);
    CHECK(rows_match(&s->rows, &p, end, "boot defaults"));
    CHECK(rd_app_status(&s->app) == RD_APP_ST_RUNNING);
    CHECK(s->app.comm.regs.app_status == RD_APP_ST_RUNNING);
    free(s->rows.v);
    free(s);
}

/* Applies `to` over Modbus at a random instant while `from` runs; checks the switch. */
static void check_switch(const rd_config *from, const rd_config *to, uint64_t seed) {
    drv *s = calloc(1, sizeof *s);
    drv_init(s);
    /* look-ahead per channel: 0 (the ISR computes the next edge when one fires) .. 2 */
    s->depth[0] = (int)(seed % 3);
    s->depth[1] = (int)((seed / 3) % 3);
    s->use_runs = (int)(seed & 1u); /* HF runs taken in one call (AVR port) or edge by edge */
    rd_store st;
    memset(&st, 0, sizeof st);
    s->port.ctx = s;
    s->port.eeprom_size = sizeof s->eeprom;
    s->port.eeprom_read = port_read;
    s->port.eeprom_write = port_write;
    rd_config tmp;
    rd_store_load(&st, &s->port, &tmp);
    CHECK(rd_store_save(&st, from) == 0); /* the beacon boots with `from` */
    boot(s);
    rd_program pa, pb;
    CHECK(rd_program_build(&pa, from) == 0);
    CHECK(rd_program_build(&pb, to) == 0);
    uint64_t pk_a = packet_ticks_q16(&pa);
    rd_test_rng = seed;
    /* start the request somewhere in packets 1..3 */
    uint64_t at = rd_rand_range(pk_a >> 16, (3 * pk_a) >> 16);
    uint64_t after = apply_config(s, to, at);
    uint64_t end = after + 4 * ((pk_a + packet_ticks_q16(&pb)) >> 16) + 1000;
    run_until(s, end);
    CHECK(s->pending_at > 0);
    CHECK(s->app.pending == 0);
    /* the switch boundary B: first packet boundary of `from` that no channel had entered yet */
    uint64_t n = 1;
    while (((n * pk_a) >> 16) <= s->pending_at)
        n++;
    /* the switch is at the first boundary after the apply unless a channel's edges fetched ahead
     * already reach into that packet: a constant channel (one no-op edge per packet) with two
     * edges of look-ahead can be three packets ahead */
    uint64_t B = 0;
    char what[96];
    snprintf(what, sizeof what, "switch %s -> %s seed %llu", rd_coding_name(from->coding),
             rd_coding_name(to->coding), (unsigned long long)seed);
    for (uint64_t k = n; k <= n + 3 && !B; k++)
        if (switched_at(&s->rows, &pa, &pb, (k * pk_a) >> 16, end, NULL))
            B = (k * pk_a) >> 16;
    if (!B)
        B = (n * pk_a) >> 16; /* report the mismatch against the first boundary */
    CHECK(switched_at(&s->rows, &pa, &pb, B, end, what));
    CHECK(rd_app_status(&s->app) == RD_APP_ST_RUNNING);
    free(s->rows.v);
    free(s);
}

static rd_config make(uint8_t coding, uint16_t id, uint8_t bits, uint8_t keys, uint64_t P) {
    rd_config c;
    rd_config_defaults(&c);
    c.coding = coding;
    c.beacon_id = id;
    c.id_bits = bits;
    c.led_keys = keys;
    c.symbol_period = P;
    c.carrier_n = 3;
    c.hf_half_period = 400;
    return c;
}

static void test_switches(void) {
    const uint64_t frame30 = ((uint64_t)16000000 << 16) / 30 + 12345; /* one frame at ~30 fps */
    rd_config rup = make(RD_CODING_RUPSOOK, 37, 9, RD_KEYS_RING_DOT, 1483833962ull);
    rd_config rup_ring = make(RD_CODING_RUPSOOK, 300, 9, RD_KEYS_RING, 1483833962ull + 777);
    rd_config tup = make(RD_CODING_TUPSOOK, 5, 5, RD_KEYS_RING_DOT, frame30 / 4);
    rd_config ups = make(RD_CODING_UPSOOK, 21, 5, RD_KEYS_RING, frame30 / 4);
    rd_config lku = make(RD_CODING_LOOKUP, 5, 5, RD_KEYS_BOTH, frame30 / 8);
    rd_config stdy = make(RD_CODING_STEADY, 0, 9, RD_KEYS_BOTH, 20000ull << 16);
    rd_config spb = make(RD_CODING_SPB, 0, 9, RD_KEYS_RING_DOT, 1483833962ull);
    for (uint64_t seed = 1; seed <= 9; seed++) {
        check_switch(&rup, &rup_ring, seed);
        check_switch(&rup_ring, &tup, seed + 100);
        check_switch(&tup, &ups, seed + 200);
        check_switch(&ups, &lku, seed + 300);
        check_switch(&lku, &stdy, seed + 400);
        check_switch(&stdy, &spb, seed + 500);
        check_switch(&spb, &rup, seed + 600);
    }
}

/* identify: both LEDs 1/4 s on, 1/4 s off for N s from a packet boundary, then the configured
 * program again from the boundary where the blinking ends. */
static void test_identify(void) {
    drv *s = calloc(1, sizeof *s);
    drv_init(s);
    boot(s);
    rd_config d;
    rd_config_defaults(&d);
    rd_program p;
    rd_program_build(&p, &d);
    uint64_t pk = packet_ticks_q16(&p);
    uint64_t at = write_reg(s, RD_HR_IDENTIFY_SECONDS, 2, (pk >> 16) + 5000);
    at = write_reg(s, RD_HR_COMMAND, RD_CMD_IDENTIFY, at);
    run_until(s, at + 5 * 16000000ull);
    CHECK(s->pending_at > 0);
    rd_program blink;
    rd_program_build_identify(&blink, 16000000);
    uint64_t n = 1;
    while (((n * pk) >> 16) <= s->pending_at)
        n++;
    int found = 0;
    for (uint64_t cand = n; cand <= n + 1 && !found; cand++) {
        uint64_t B = (cand * pk) >> 16, E = B + 2 * 16000000ull; /* 2 s = 4 blink periods */
        rd_rows want = {0};
        append_program(&want, &p, 0, B);
        append_program(&want, &blink, B, E);
        append_program(&want, &p, E, s->now);
        if (rows_same(&s->rows, &want, s->now, cand == n + 1 ? "identify" : NULL))
            found = 1;
        /* the blink itself: both LEDs together, 4 on-edges 1/2 s apart */
        if (found) {
            size_t on = 0;
            for (size_t i = 0; i < want.n; i++)
                if (want.v[i].tick >= B && want.v[i].tick < E) {
                    CHECK(want.v[i].ring == want.v[i].dot);
                    on += want.v[i].ring;
                    CHECK((want.v[i].tick - B) % 4000000u == 0);
                }
            CHECK_EQ_U64(on, 4);
        }
        free(want.v);
    }
    CHECK(found);
    CHECK(rd_app_status(&s->app) == RD_APP_ST_RUNNING);
    free(s->rows.v);
    free(s);
}

/* An apply during identify ends the blink at the next blink boundary with the new config. */
static void test_apply_ends_identify(void) {
    drv *s = calloc(1, sizeof *s);
    drv_init(s);
    boot(s);
    rd_config d;
    rd_config_defaults(&d);
    rd_config n = d;
    n.beacon_id = 99;
    n.led_keys = RD_KEYS_BOTH;
    rd_program p, q, blink;
    rd_program_build(&p, &d);
    rd_program_build(&q, &n);
    rd_program_build_identify(&blink, 16000000);
    uint64_t at = write_reg(s, RD_HR_IDENTIFY_SECONDS, 10, 100000);
    at = write_reg(s, RD_HR_COMMAND, RD_CMD_IDENTIFY, at);
    run_until(s, at + 8000000); /* the blink has started */
    CHECK(rd_app_status(&s->app) & RD_APP_ST_IDENTIFY);
    uint64_t B = 0;
    for (size_t i = 0; i < s->rows.n; i++) /* identify start: first row with both LEDs on */
        if (s->rows.v[i].ring && s->rows.v[i].dot) {
            B = s->rows.v[i].tick;
            break;
        }
    CHECK(B > 0);
    s->pending_at = 0;
    uint64_t after = apply_config(s, &n, s->now);
    run_until(s, after + 20000000);
    CHECK(s->pending_at > after - 200000);
    /* the new config starts at the first blink boundary (every 1/2 s from B) after the apply */
    uint64_t E = B;
    while (E <= s->pending_at)
        E += 8000000;
    rd_rows want = {0};
    append_program(&want, &p, 0, B);
    append_program(&want, &blink, B, E);
    append_program(&want, &q, E, s->now);
    CHECK(rows_same(&s->rows, &want, s->now, "apply during identify"));
    CHECK(rd_app_status(&s->app) == RD_APP_ST_RUNNING);
    free(want.v);
    free(s->rows.v);
    free(s);
}

/* A saved config that fails the program check: LEDs dark, status says why. */
static void test_invalid_saved_config(void) {
    drv *s = calloc(1, sizeof *s);
    drv_init(s);
    s->port.ctx = s;
    s->port.eeprom_size = sizeof s->eeprom;
    s->port.eeprom_read = port_read;
    s->port.eeprom_write = port_write;
    rd_store st;
    rd_config c;
    rd_store_load(&st, &s->port, &c);
    c.coding = RD_CODING_LOOKUP;
    c.id_bits = 7;
    c.beacon_id = 0x70; /* contains the header 1110 */
    c.led_keys = RD_KEYS_BOTH;
    CHECK(rd_store_save(&st, &c) == 0);
    boot(s);
    run_until(s, 16000000);
    CHECK(s->rows.n == 1 && s->rows.v[0].tick == 0 && s->rows.v[0].ring == 0 &&
          s->rows.v[0].dot == 0);
    CHECK_EQ_U64(rd_app_status(&s->app),
                 RD_APP_ST_CONFIG_INVALID | ((uint16_t)RD_PERR_LOOKUP_ID << 8));
    free(s->rows.v);
    free(s);
}

static void test_reboot_command(void) {
    drv *s = calloc(1, sizeof *s);
    drv_init(s);
    boot(s);
    uint64_t at = write_reg(s, RD_HR_UNLOCK, RD_UNLOCK_KEY, 1000);
    at = write_reg(s, RD_HR_COMMAND, RD_CMD_REBOOT, at);
    run_until(s, at + 16000);
    CHECK(s->reboots == 1);
    free(s->rows.v);
    free(s);
}

int main(void) {
    test_boot_defaults();
    test_switches();
    test_identify();
    test_apply_ends_identify();
    test_invalid_saved_config();
    test_reboot_command();
    printf("core_app: rd_app is %zu bytes (rd_comm %zu, programs %zu)\n", sizeof(rd_app),
           sizeof(rd_comm), sizeof(rd_program) * RD_APP_SLOTS);
    TEST_DONE("core_app");
}
