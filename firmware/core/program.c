/* program.c - validation and precomputation of a transmission program (SPEC §2-§4). */
#include "program.h"

#include <string.h>

#include "port.h"

/* One symbol character's kind in a coding (SPEC §3): type, first logical level, chips. */
typedef struct kind_def {
    char sym;
    uint8_t type;
    uint8_t first;
    uint16_t chips;
} kind_def;

/* The symbol kinds of a coding; returns how many (0 for an unknown coding). */
static uint8_t kinds_of(const rd_config *cfg, kind_def k[3]) {
    uint16_t n = cfg->carrier_n;
    switch (cfg->coding) {
    case RD_CODING_OFF:
        k[0] = (kind_def){'O', RD_KIND_LEVEL, 0, 1};
        return 1;
    case RD_CODING_STEADY:
    case RD_CODING_RUPSOOK:
    case RD_CODING_SPB:
        k[0] = (kind_def){'H', RD_KIND_LEVEL, 1, 1};
        k[1] = (kind_def){'L', RD_KIND_LEVEL, 0, 1};
        return 2;
    case RD_CODING_TUPSOOK: /* §3.2: X ring phase 0, Y phase 180 degrees, 2n chips */
        k[0] = (kind_def){'X', RD_KIND_CARRIER, 1, (uint16_t)(2 * n)};
        k[1] = (kind_def){'Y', RD_KIND_CARRIER, 0, (uint16_t)(2 * n)};
        return 2;
    case RD_CODING_UPSOOK: /* §3.3: MARK first chip 1, SPACE first chip 0, 2n chips */
        k[0] = (kind_def){'F', RD_KIND_HF, 1, 1};
        k[1] = (kind_def){'M', RD_KIND_CARRIER, 1, (uint16_t)(2 * n)};
        k[2] = (kind_def){'S', RD_KIND_CARRIER, 0, (uint16_t)(2 * n)};
        return 3;
    case RD_CODING_UFSOOK: /* §3.4, eq. 2.1-2.2: MARK (n - 1/2) f_CAM, SPACE n f_CAM over 2 T_CAM */
        k[0] = (kind_def){'F', RD_KIND_HF, 1, 1};
        k[1] = (kind_def){'M', RD_KIND_CARRIER, 1, (uint16_t)(4 * n - 2)};
        k[2] = (kind_def){'S', RD_KIND_CARRIER, 1, (uint16_t)(4 * n)};
        return 3;
    case RD_CODING_LOOKUP: /* §3.5: 1 = full-power blink (2n chips), 0 = half brightness (HF) */
        k[0] = (kind_def){'1', RD_KIND_CARRIER, 1, (uint16_t)(2 * n)};
        k[1] = (kind_def){'0', RD_KIND_HF, 1, 1};
        return 2;
    default:
        return 0;
    }
}

static int uses_carrier(uint8_t coding) {
    return coding == RD_CODING_TUPSOOK || coding == RD_CODING_UPSOOK ||
           coding == RD_CODING_UFSOOK || coding == RD_CODING_LOOKUP;
}

static int uses_hf(uint8_t coding) {
    return coding == RD_CODING_UPSOOK || coding == RD_CODING_UFSOOK || coding == RD_CODING_LOOKUP;
}

/* led_keys the coding runs with (TUPSOOK forces ring/dot, §3.2), or 0xFF for an unknown value.
 * Every other coding maps its logical levels through the §2 table, ring_dot included (the shared
 * vectors have ring_dot UPSOOK, UFSOOK and Lookup programs). */
static uint8_t effective_keys(const rd_config *cfg) {
    if (cfg->led_keys > RD_KEYS_RING_DOT)
        return 0xFF;
    return cfg->coding == RD_CODING_TUPSOOK ? RD_KEYS_RING_DOT : cfg->led_keys;
}

int rd_program_check(const rd_config *cfg) {
    int n = rd_encode_length(cfg);
    if (n < 0)
        return -n;
    if (effective_keys(cfg) == 0xFF)
        return RD_PERR_KEYS;
    if (uses_carrier(cfg->coding) && cfg->carrier_n == 0)
        return RD_PERR_CARRIER;
    uint64_t P = cfg->symbol_period;
    const uint64_t min_edge = (uint64_t)RD_MIN_CHIP_TICKS << 16;
    if (P < min_edge)
        return RD_PERR_PERIOD_SMALL;
    if (P > ((uint64_t)RD_MAX_PACKET_TICKS << 16) / (uint64_t)n)
        return RD_PERR_PERIOD_LARGE;
    kind_def k[3];
    uint8_t nk = kinds_of(cfg, k);
    for (uint8_t i = 0; i < nk; i++)
        if (P / k[i].chips < min_edge)
            return RD_PERR_PERIOD_SMALL;
    if (uses_hf(cfg->coding)) {
        /* H at least the minimum edge spacing, and at least one full HF period per symbol. */
        if (cfg->hf_half_period < RD_MIN_HF_TICKS || (P >> 16) < 2u * (uint64_t)cfg->hf_half_period)
            return RD_PERR_HF;
    }
    return RD_PERR_OK;
}

/* Fills p from a configuration already known to be valid. */
static void fill(rd_program *p, const rd_config *cfg) {
    char sym[RD_MAX_SYMBOLS + 1];
    kind_def k[3];
    int n = rd_encode(cfg, sym);
    memset(p, 0, sizeof *p);
    p->coding = cfg->coding;
    p->nsym = (uint8_t)n;
    p->nkinds = kinds_of(cfg, k);
    p->hf_half = cfg->hf_half_period;
    uint64_t P = cfg->symbol_period;
    p->p_tick = (uint32_t)(P >> 16);
    p->p_frac = (uint16_t)P;
    uint64_t pk = P * (uint64_t)n;
    p->pk_tick = (uint32_t)(pk >> 16);
    p->pk_frac = (uint16_t)pk;
    for (uint8_t i = 0; i < p->nkinds; i++) {
        rd_symkind *d = &p->kind[i];
        d->type = k[i].type;
        d->first = k[i].first;
        d->chips = k[i].chips;
        uint64_t q = P / k[i].chips; /* SPEC §4: floor(i P / c) = i q + floor(i r / c) */
        d->q_tick = (uint32_t)(q >> 16);
        d->q_frac = (uint16_t)q;
        d->r = (uint16_t)(P % k[i].chips);
    }
    for (int s = 0; s < n; s++) {
        uint8_t idx = 0;
        while (idx < p->nkinds && k[idx].sym != sym[s])
            idx++;
        p->seq[s >> 2] |= (uint8_t)(idx << ((s & 3) * 2));
    }
    uint8_t keys = effective_keys(cfg);
    p->keys = keys;
    p->mask[RD_CH_RING] = 1;
    p->inv[RD_CH_RING] = 0;
    p->mask[RD_CH_DOT] = keys == RD_KEYS_RING ? 0 : 1;
    p->inv[RD_CH_DOT] = keys == RD_KEYS_RING_DOT ? 1 : 0;
    if (cfg->coding == RD_CODING_OFF) {
        p->mask[RD_CH_RING] = p->mask[RD_CH_DOT] = 0;
        p->inv[RD_CH_RING] = p->inv[RD_CH_DOT] = 0;
    }
}

int rd_program_build(rd_program *p, const rd_config *cfg) {
    int err = rd_program_check(cfg);
    if (err) {
        rd_config off = *cfg;
        off.coding = RD_CODING_OFF;
        off.led_keys = RD_KEYS_BOTH;
        fill(p, &off);
        return err;
    }
    fill(p, cfg);
    return RD_PERR_OK;
}

void rd_program_build_identify(rd_program *p, uint32_t tick_hz) {
    rd_config c;
    memset(&c, 0, sizeof c);
    c.coding = RD_CODING_SPB; /* H L, one chip each: on 1/4 s, off 1/4 s */
    c.led_keys = RD_KEYS_BOTH;
    c.symbol_period = ((uint64_t)tick_hz << 16) / 4u;
    fill(p, &c);
}
