/* core_program.c - encoder symbol strings (SPEC §3) and rd_program_check() cases. */
#include <string.h>

#include "core_test.h"
#include "encoder.h"
#include "program.h"

static rd_config base(uint8_t coding, uint16_t id, uint8_t bits) {
    rd_config c;
    rd_config_defaults(&c);
    c.coding = coding;
    c.beacon_id = id;
    c.id_bits = bits;
    c.led_keys = coding == RD_CODING_RUPSOOK || coding == RD_CODING_TUPSOOK ? RD_KEYS_RING_DOT
                                                                            : RD_KEYS_BOTH;
    c.carrier_n = 4;
    c.hf_half_period = 400;
    c.symbol_period = ((uint64_t)16000000 << 16) / 30; /* one frame at 30 fps */
    if (coding == RD_CODING_UFSOOK)
        c.symbol_period *= 2;
    if (coding == RD_CODING_RUPSOOK || coding == RD_CODING_SPB)
        c.symbol_period = 1483833962ull;
    return c;
}

static void expect_symbols(rd_config c, const char *want) {
    char got[RD_MAX_SYMBOLS + 1];
    int n = rd_encode(&c, got);
    if (n != (int)strlen(want) || strcmp(got, want) != 0) {
        fprintf(stderr, "%s id=%u bits=%u: got '%s' (%d), want '%s'\n", rd_coding_name(c.coding),
                c.beacon_id, c.id_bits, got, n, want);
        rd_test_failures++;
    }
}

static void test_symbols(void) {
    /* RUPSOOK, eq. 5.1/5.2: 37 = 0b100101 */
    expect_symbols(base(RD_CODING_RUPSOOK, 37, 6), "LHHHL"
                                                   "HLLHLHHLLHHL");
    rd_config c = base(RD_CODING_RUPSOOK, 37, 6);
    c.header = RD_HEADER_SHORT;
    expect_symbols(c, "HHHL"
                      "HLLHLHHLLHHL");
    expect_symbols(base(RD_CODING_RUPSOOK, 0, 1), "LHHHLLH");
    expect_symbols(base(RD_CODING_TUPSOOK, 5, 3), "YXXXY"
                                                  "XYYXXY");
    expect_symbols(base(RD_CODING_UPSOOK, 5, 3), "FM"
                                                 "MSM");
    expect_symbols(base(RD_CODING_UFSOOK, 6, 3), "FM"
                                                 "MMS");
    expect_symbols(base(RD_CODING_LOOKUP, 0x45, 7), "1110"
                                                    "1000101");
    expect_symbols(base(RD_CODING_SPB, 0, 1), "HL");
    expect_symbols(base(RD_CODING_STEADY, 0, 1), "H");
    expect_symbols(base(RD_CODING_OFF, 0, 1), "O");
    /* 16 bits, MSB first */
    expect_symbols(base(RD_CODING_UPSOOK, 0x8001, 16), "FM"
                                                       "MSSSSSSSSSSSSSSM");
    c = base(RD_CODING_RUPSOOK, 0xFFFF, 16);
    char s[RD_MAX_SYMBOLS + 1];
    CHECK(rd_encode(&c, s) == RD_MAX_SYMBOLS);
}

static void expect_check(rd_config c, int want, const char *what) {
    int got = rd_program_check(&c);
    if (got != want) {
        fprintf(stderr, "%s: rd_program_check = %d, want %d\n", what, got, want);
        rd_test_failures++;
    }
    rd_program p;
    int built = rd_program_build(&p, &c);
    CHECK(built == want);
    if (want) /* a rejected config builds the dark `off` program */
        CHECK(p.coding == RD_CODING_OFF && p.mask[0] == 0 && p.mask[1] == 0 && p.inv[0] == 0 &&
              p.inv[1] == 0);
}

static void test_validator(void) {
    static const uint8_t all[] = {RD_CODING_RUPSOOK, RD_CODING_TUPSOOK, RD_CODING_UPSOOK,
                                  RD_CODING_UFSOOK, RD_CODING_LOOKUP};
    for (size_t i = 0; i < sizeof all; i++) {
        rd_config c = base(all[i], 1, 5);
        expect_check(c, RD_PERR_OK, "valid");
        c.id_bits = 0;
        expect_check(c, RD_PERR_BITS, "bits 0");
        c.id_bits = 17;
        expect_check(c, RD_PERR_BITS, "bits 17");
        c = base(all[i], 32, 5);
        expect_check(c, RD_PERR_ID, "id 32 with 5 bits");
        c = base(all[i], 0xFFFF, 16);
        if (all[i] != RD_CODING_LOOKUP)
            expect_check(c, RD_PERR_OK, "id 65535 with 16 bits");
        c = base(all[i], 1, 5);
        c.symbol_period = 0;
        expect_check(c, RD_PERR_PERIOD_SMALL, "period 0");
        c.symbol_period = ((uint64_t)RD_MAX_PACKET_TICKS << 16);
        expect_check(c, RD_PERR_PERIOD_LARGE, "period huge");
        c = base(all[i], 1, 5);
        c.led_keys = 3;
        expect_check(c, RD_PERR_KEYS, "keys 3");
    }
    for (size_t i = 1; i < sizeof all; i++) { /* codings with a carrier */
        rd_config c = base(all[i], 1, 5);
        c.carrier_n = 0;
        expect_check(c, RD_PERR_CARRIER, "carrier_n 0");
        c.carrier_n = 255; /* 510 or more chips in 80000 ticks: below the minimum chip length */
        c.symbol_period = (uint64_t)80000 << 16;
        expect_check(c, RD_PERR_PERIOD_SMALL, "carrier too fast");
    }
    /* RUPSOOK: short header needs LSB 1; header value range */
    rd_config c = base(RD_CODING_RUPSOOK, 36, 6);
    c.header = RD_HEADER_SHORT;
    expect_check(c, RD_PERR_SHORT_HEADER, "short header, LSB 0");
    c.beacon_id = 37;
    expect_check(c, RD_PERR_OK, "short header, LSB 1");
    c.header = 2;
    expect_check(c, RD_PERR_HEADER, "header 2");
    /* RUPSOOK symbol must be at least RD_MIN_CHIP_TICKS long */
    c = base(RD_CODING_RUPSOOK, 1, 5);
    c.symbol_period = ((uint64_t)RD_MIN_CHIP_TICKS << 16) - 1;
    expect_check(c, RD_PERR_PERIOD_SMALL, "rupsook period below minimum");
    c.symbol_period += 1;
    expect_check(c, RD_PERR_OK, "rupsook period at minimum");
    /* TUPSOOK ignores led_keys (forced ring_dot) */
    c = base(RD_CODING_TUPSOOK, 1, 5);
    c.led_keys = RD_KEYS_BOTH;
    expect_check(c, RD_PERR_OK, "tupsook keys both");
    rd_program p;
    rd_program_build(&p, &c);
    CHECK(p.keys == RD_KEYS_RING_DOT);
    /* UPSOOK / UFSOOK / Lookup: every key mapping (ring_dot as in the shared vectors); HF limits */
    static const uint8_t hf[] = {RD_CODING_UPSOOK, RD_CODING_UFSOOK, RD_CODING_LOOKUP};
    for (size_t i = 0; i < sizeof hf; i++) {
        c = base(hf[i], 1, 5);
        c.led_keys = RD_KEYS_RING_DOT;
        expect_check(c, RD_PERR_OK, "ring_dot keys");
        c.led_keys = RD_KEYS_RING;
        expect_check(c, RD_PERR_OK, "ring keys");
        c.hf_half_period = RD_MIN_HF_TICKS - 1;
        expect_check(c, RD_PERR_HF, "HF too fast");
        c.hf_half_period = 0;
        expect_check(c, RD_PERR_HF, "HF 0");
        c.hf_half_period = 65535; /* not one full HF period per symbol at short periods */
        c.symbol_period = (uint64_t)(2 * 65535 - 1) << 16;
        c.carrier_n = 1;
        expect_check(c, RD_PERR_HF, "HF period longer than symbol");
    }
    /* Lookup: header 1110 must not reappear in the cyclic packet */
    c = base(RD_CODING_LOOKUP, 0x70, 7); /* 1110 + 1110000 */
    expect_check(c, RD_PERR_LOOKUP_ID, "lookup id containing 1110");
    c = base(RD_CODING_LOOKUP, 0x0E, 7); /* 1110 + 0001110 */
    expect_check(c, RD_PERR_LOOKUP_ID, "lookup id ending in 1110");
    c = base(RD_CODING_LOOKUP, 0x07, 7); /* 1110 + 0000111: "111" + "1110" wraps as 1111110 */
    expect_check(c, RD_PERR_OK, "lookup id 0x07");
    c = base(RD_CODING_LOOKUP, 0x45, 7);
    expect_check(c, RD_PERR_OK, "lookup id 0x45");
    /* count the valid 7-bit Lookup codes with a brute-force cyclic search of our own */
    int valid = 0, agree = 1;
    for (unsigned id = 0; id < 128; id++) {
        char s[12];
        memcpy(s, "1110", 4);
        for (int b = 0; b < 7; b++)
            s[4 + b] = (char)('0' + ((id >> (6 - b)) & 1));
        int found = 0;
        for (int p0 = 1; p0 < 11; p0++)
            if (s[p0 % 11] == '1' && s[(p0 + 1) % 11] == '1' && s[(p0 + 2) % 11] == '1' &&
                s[(p0 + 3) % 11] == '0')
                found = 1;
        rd_config l = base(RD_CODING_LOOKUP, (uint16_t)id, 7);
        int ok = rd_program_check(&l) == RD_PERR_OK;
        valid += ok;
        if (ok == found)
            agree = 0;
    }
    CHECK(agree);
    CHECK(valid > 0 && valid < 128);
    /* service codings: coding out of range; steady, off and spb run on the configured period
     * (one packet = one symbol, or HL), so it must be valid too; they ignore ID and bits */
    c = base(RD_CODING_RUPSOOK, 1, 5);
    c.coding = 8;
    expect_check(c, RD_PERR_CODING, "coding 8");
    static const uint8_t service[] = {RD_CODING_STEADY, RD_CODING_OFF, RD_CODING_SPB};
    for (size_t i = 0; i < sizeof service; i++) {
        c = base(service[i], 1000, 3);
        c.id_bits = 0;
        expect_check(c, RD_PERR_OK, "service coding ignores id and bits");
        c.symbol_period = 0;
        expect_check(c, RD_PERR_PERIOD_SMALL, "service coding period 0");
    }
}

static void test_program_layout(void) {
    rd_config c = base(RD_CODING_UFSOOK, 0x15, 5);
    rd_program p;
    CHECK(rd_program_build(&p, &c) == 0);
    CHECK(p.nsym == 7);
    const char *want = "FMMSMSM";
    for (uint8_t s = 0; s < p.nsym; s++) {
        const rd_symkind *k = &p.kind[rd_program_kind_of(&p, s)];
        uint16_t chips = want[s] == 'F' ? 1 : want[s] == 'M' ? 14 : 16; /* 4n - 2, 4n */
        CHECK(k->chips == chips);
        CHECK(k->type == (want[s] == 'F' ? RD_KIND_HF : RD_KIND_CARRIER));
        uint64_t P = c.symbol_period;
        CHECK(((uint64_t)k->q_tick << 16 | k->q_frac) == P / k->chips);
        CHECK(k->r == P % k->chips);
    }
    CHECK((((uint64_t)p.pk_tick << 16) | p.pk_frac) == 7 * c.symbol_period);
    rd_program_build_identify(&p, 16000000);
    CHECK(p.nsym == 2 && p.p_tick == 4000000 && p.p_frac == 0);
    CHECK(p.mask[0] == 1 && p.mask[1] == 1 && p.inv[0] == 0 && p.inv[1] == 0);
}

int main(void) {
    test_symbols();
    test_validator();
    test_program_layout();
    TEST_DONE("core_program");
}
