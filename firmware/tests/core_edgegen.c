/* core_edgegen.c - the edge generator against a literal implementation of SPEC §4, long runs
 * that must end exactly at floor(k P / 65536), packet-start edges and restarts. */
#include <string.h>

#include "core_edges.h"
#include "core_test.h"
#include "edgegen.h"
#include "program.h"

static int rows_equal(const rd_rows *a, const rd_rows *b, const char *what) {
    if (a->n != b->n) {
        fprintf(stderr, "%s: %zu rows vs %zu reference rows\n", what, a->n, b->n);
        return 0;
    }
    for (size_t i = 0; i < a->n; i++)
        if (a->v[i].tick != b->v[i].tick || a->v[i].ring != b->v[i].ring ||
            a->v[i].dot != b->v[i].dot) {
            fprintf(stderr, "%s: row %zu: %llu %u %u vs reference %llu %u %u\n", what, i,
                    (unsigned long long)a->v[i].tick, a->v[i].ring, a->v[i].dot,
                    (unsigned long long)b->v[i].tick, b->v[i].ring, b->v[i].dot);
            return 0;
        }
    return 1;
}

/* A random valid configuration of `coding` with moderate edge counts. */
static rd_config random_config(uint8_t coding) {
    rd_config c;
    for (;;) {
        rd_config_defaults(&c);
        c.coding = coding;
        c.id_bits = (uint8_t)rd_rand_range(1, 16);
        c.beacon_id = (uint16_t)rd_rand_range(0, (1u << c.id_bits) - 1);
        c.header = (uint8_t)rd_rand_range(0, 1);
        c.led_keys = (uint8_t)rd_rand_range(0, 2);
        c.carrier_n = (uint8_t)rd_rand_range(1, 12);
        c.hf_half_period = (uint16_t)rd_rand_range(RD_MIN_HF_TICKS, 900);
        uint64_t min_ticks =
            coding == RD_CODING_RUPSOOK || coding == RD_CODING_SPB ? RD_MIN_CHIP_TICKS : 8000;
        c.symbol_period = rd_rand_range(min_ticks << 16, 60000ull << 16);
        if (rd_rand() % 4 == 0) /* sometimes an exact whole number of ticks */
            c.symbol_period &= ~0xFFFFull;
        if (rd_program_check(&c) == RD_PERR_OK)
            return c;
    }
}

static void test_against_reference(void) {
    static const uint8_t codings[] = {RD_CODING_OFF,     RD_CODING_STEADY, RD_CODING_RUPSOOK,
                                      RD_CODING_TUPSOOK, RD_CODING_UPSOOK, RD_CODING_UFSOOK,
                                      RD_CODING_LOOKUP,  RD_CODING_SPB};
    for (size_t ci = 0; ci < sizeof codings; ci++) {
        for (int trial = 0; trial < 40; trial++) {
            rd_config c = random_config(codings[ci]);
            rd_program p;
            CHECK(rd_program_build(&p, &c) == 0);
            rd_rows a = {0}, b = {0};
            uint64_t packets = rd_rand_range(1, 4);
            uint64_t end_a = generate_rows(&p, packets, &a);
            uint64_t end_b = reference_rows(&p, packets, &b);
            char what[160];
            snprintf(what, sizeof what, "%s id=%u bits=%u keys=%u P=%llu n=%u H=%u",
                     rd_coding_name(c.coding), c.beacon_id, c.id_bits, c.led_keys,
                     (unsigned long long)c.symbol_period, c.carrier_n, c.hf_half_period);
            CHECK_EQ_U64(end_a, end_b);
            CHECK(rows_equal(&a, &b, what));
            free(a.v);
            free(b.v);
        }
    }
}

/* 10^6 RUPSOOK symbols (40000 packets of M = 25) with a fractional period long enough that the
 * 32-bit tick wraps many times: every edge equals the reference and the run ends exactly at
 * floor(10^6 P / 65536). */
static void test_million_symbols(void) {
    rd_config c;
    rd_config_defaults(&c);
    c.coding = RD_CODING_RUPSOOK;
    c.id_bits = 10;
    c.beacon_id = 0x2B5;
    c.header = RD_HEADER_LONG;
    c.led_keys = RD_KEYS_RING_DOT;
    c.symbol_period = (uint64_t)50000 * 65536 + 24247; /* 50000.37 ticks */
    rd_program p;
    CHECK(rd_program_build(&p, &c) == 0);
    CHECK_EQ_U64(p.nsym, 25);
    const uint64_t packets = 40000, k = packets * 25;
    rd_rows a = {0}, b = {0};
    uint64_t end = generate_rows(&p, packets, &a);
    CHECK_EQ_U64(end, (k * c.symbol_period) >> 16);
    CHECK(end > ((uint64_t)1 << 33)); /* the 32-bit tick wrapped */
    reference_rows(&p, packets, &b);
    CHECK(rows_equal(&a, &b, "10^6 symbols"));
    free(a.v);
    free(b.v);

    /* The same with a TUPSOOK carrier (chips of fractional length), 10^6 symbols: end tick exact;
     * the first 10^5 symbols row by row against the reference. */
    c.coding = RD_CODING_TUPSOOK;
    c.carrier_n = 3;
    c.id_bits = 10; /* M = 25 again */
    c.symbol_period = (uint64_t)533333 * 65536 + 43690;
    CHECK(rd_program_build(&p, &c) == 0);
    rd_chev ring = {0};
    end = run_channel(&p, RD_CH_RING, packets, &ring, NULL);
    CHECK_EQ_U64(end, (k * c.symbol_period) >> 16);
    free(ring.tick);
    free(ring.level);
    rd_rows ta = {0}, tb = {0};
    generate_rows(&p, packets / 10, &ta);
    reference_rows(&p, packets / 10, &tb);
    CHECK(rows_equal(&ta, &tb, "10^5 TUPSOOK symbols"));
    free(ta.v);
    free(tb.v);
}

/* Each packet's first edge is returned (no-op when unchanged) at floor(n M P / 65536); a constant
 * channel returns only those. */
static void test_packet_starts(void) {
    rd_config c;
    rd_config_defaults(&c);
    c.coding = RD_CODING_UPSOOK;
    c.led_keys = RD_KEYS_RING; /* dot constant off */
    c.id_bits = 5;
    c.beacon_id = 21;
    c.carrier_n = 4;
    c.symbol_period = ((uint64_t)16000000 << 16) / 30 + 7;
    rd_program p;
    CHECK(rd_program_build(&p, &c) == 0);
    rd_eg g;
    rd_edge e;
    rd_eg_start(&g, 0);
    uint64_t M = p.nsym;
    for (uint64_t n = 0; n < 50; n++) {
        CHECK(rd_eg_next(&g, &p, RD_CH_DOT, &e) == RD_EG_EDGE);
        CHECK_EQ_U64(e.tick, (uint32_t)((n * M * c.symbol_period) >> 16));
        CHECK_EQ_U64(e.level, 0);
        CHECK(rd_eg_next(&g, &p, RD_CH_DOT, &e) == RD_EG_PACKET_END);
    }
    /* ring: first edge of each packet at the packet start, level 1 (HF starts high) */
    rd_eg_start(&g, 1000);
    for (uint64_t n = 0; n < 5; n++) {
        CHECK(rd_eg_next(&g, &p, RD_CH_RING, &e) == RD_EG_EDGE);
        CHECK_EQ_U64(e.tick, (uint32_t)(1000 + ((n * M * c.symbol_period) >> 16)));
        CHECK_EQ_U64(e.level, 1);
        while (rd_eg_next(&g, &p, RD_CH_RING, &e) == RD_EG_EDGE)
            ;
    }
}

/* rd_eg_restart(): the new program's tick 0 is the old packet's end tick, fraction dropped. */
static void test_restart(void) {
    rd_config a, b;
    rd_config_defaults(&a);
    a.coding = RD_CODING_RUPSOOK;
    a.symbol_period = 1483874851ull; /* 22641.8 ticks */
    b = a;
    b.beacon_id = 300;
    b.symbol_period = 1000 * 65536 + 12345;
    rd_program pa, pb;
    CHECK(rd_program_build(&pa, &a) == 0);
    CHECK(rd_program_build(&pb, &b) == 0);
    rd_eg g;
    rd_edge e;
    rd_eg_start(&g, 0);
    while (rd_eg_next(&g, &pa, RD_CH_RING, &e) == RD_EG_EDGE)
        ;
    uint32_t boundary = rd_eg_boundary_tick(&g);
    CHECK_EQ_U64(boundary, (pa.nsym * a.symbol_period) >> 16);
    rd_eg_restart(&g);
    /* the new program from `boundary`: compare with a fresh generator started there */
    rd_eg h;
    rd_edge f;
    rd_eg_start(&h, boundary);
    for (;;) {
        uint8_t s1 = rd_eg_next(&g, &pb, RD_CH_RING, &e);
        uint8_t s2 = rd_eg_next(&h, &pb, RD_CH_RING, &f);
        CHECK(s1 == s2);
        if (s1 != RD_EG_EDGE || s2 != RD_EG_EDGE)
            break;
        CHECK_EQ_U64(e.tick, f.tick);
        CHECK_EQ_U64(e.level, f.level);
    }
    CHECK_EQ_U64(rd_eg_boundary_tick(&g), boundary + ((pb.nsym * b.symbol_period) >> 16));
}

/* rd_eg_take_hf_run(): expanding each run (n toggles H apart, alternating levels) gives exactly
 * the edges rd_eg_next() returns one by one, over random HF programs, caps and packet ends. */
static void test_hf_runs(void) {
    static const uint8_t codings[] = {RD_CODING_UPSOOK, RD_CODING_UFSOOK, RD_CODING_LOOKUP,
                                      RD_CODING_RUPSOOK};
    uint64_t runs = 0;
    for (size_t ci = 0; ci < sizeof codings; ci++) {
        for (int trial = 0; trial < 30; trial++) {
            rd_config c = random_config(codings[ci]);
            rd_program p;
            CHECK(rd_program_build(&p, &c) == 0);
            uint16_t max = (uint16_t)(trial % 3 == 0 ? rd_rand_range(1, 5) : 0xFFFFu);
            for (uint8_t ch = 0; ch < RD_CHANNELS; ch++) {
                rd_eg a, b;
                uint32_t t0 = (uint32_t)rd_rand();
                rd_eg_start(&a, t0);
                rd_eg_start(&b, t0);
                rd_edge ea, eb;
                for (int pk = 0; pk < 3; pk++) {
                    for (;;) {
                        uint8_t sa = rd_eg_next(&a, &p, ch, &ea);
                        uint8_t sb = rd_eg_next(&b, &p, ch, &eb);
                        CHECK_EQ_U64(sa, sb);
                        if (sa != RD_EG_EDGE)
                            break;
                        CHECK_EQ_U64(ea.tick, eb.tick);
                        CHECK_EQ_U64(ea.level, eb.level);
                        uint16_t n = rd_eg_take_hf_run(&a, &p, max);
                        CHECK(n <= max);
                        CHECK(n == 0 || p.kind[rd_program_kind_of(&p, a.sym)].type == RD_KIND_HF);
                        runs += n > 0;
                        for (uint16_t j = 1; j <= n; j++) {
                            CHECK_EQ_U64(rd_eg_next(&b, &p, ch, &eb), RD_EG_EDGE);
                            CHECK_EQ_U64(eb.tick, ea.tick + (uint32_t)j * p.hf_half);
                            CHECK_EQ_U64(eb.level, (uint8_t)(ea.level ^ (j & 1u)));
                        }
                        CHECK_EQ_U64(a.level, b.level);
                    }
                    CHECK_EQ_U64(rd_eg_boundary_tick(&a), rd_eg_boundary_tick(&b));
                }
            }
        }
    }
    CHECK(runs > 100);
}

int main(void) {
    test_against_reference();
    CHECK_EQ_U64(rd_nonincreasing_edges, 0);
    test_million_symbols();
    test_packet_starts();
    test_restart();
    test_hf_runs();
    CHECK_EQ_U64(rd_nonincreasing_edges, 0);
    TEST_DONE("core_edgegen");
}
