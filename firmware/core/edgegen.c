/* edgegen.c - per-channel edge stream, SPEC §4, in split Q16 arithmetic. */
#include "edgegen.h"

/* States: at a packet start; inside a constant channel's packet; inside a symbol whose next event
 * is its end (LEVEL), a chip boundary (CARRIER) or an HF toggle (HF). */
enum { EG_START = 0, EG_CONST = 1, EG_LEVEL = 2, EG_CARRIER = 3, EG_HF = 4 };

/* (*t, *f) += (dt, df): a Q16 time split in whole ticks and a 16-bit fraction. */
static inline void q16_add(uint32_t *t, uint16_t *f, uint32_t dt, uint16_t df) {
    uint32_t sum = (uint32_t)*f + df;
    *f = (uint16_t)sum;
    *t += dt + (sum >> 16);
}

/* floor((a + b) / 65536) of two split Q16 times. */
static inline uint32_t q16_tick(uint32_t at, uint16_t af, uint32_t bt, uint16_t bf) {
    return at + bt + (((uint32_t)af + bf) >> 16);
}

static inline uint8_t map_level(const rd_program *p, uint8_t ch, uint8_t logical) {
    return (uint8_t)((logical & p->mask[ch]) ^ p->inv[ch]);
}

void rd_eg_start(rd_eg *g, uint32_t tick0) {
    g->s_tick = tick0;
    g->s_frac = 0;
    g->o_tick = 0;
    g->o_frac = 0;
    g->end_tick = 0;
    g->hf_next = 0;
    g->acc = 0;
    g->chip = 0;
    g->sym = 0;
    g->state = EG_START;
    g->level = 0;
    g->k = 0;
}

void rd_eg_restart(rd_eg *g) {
    g->s_frac = 0;
    g->sym = 0;
    g->state = EG_START;
}

/* Sets up symbol g->sym starting at S = (s_tick, s_frac); returns its first logical level. */
static uint8_t begin_symbol(rd_eg *g, const rd_program *p) {
    const rd_symkind *d = &p->kind[rd_program_kind_of(p, g->sym)];
    g->k = d;
    g->chip = 1;
    g->o_tick = 0;
    g->o_frac = 0;
    g->acc = 0;
    if (d->type == RD_KIND_HF) {
        g->state = EG_HF;
        g->end_tick = q16_tick(g->s_tick, g->s_frac, p->p_tick, p->p_frac);
        g->hf_next = g->s_tick + p->hf_half;
        return 1;
    }
    g->state = d->type == RD_KIND_CARRIER ? EG_CARRIER : EG_LEVEL;
    return d->first;
}

#if defined(__GNUC__)
#define RD_NOINLINE __attribute__((noinline))
#else
#define RD_NOINLINE
#endif

/* Inside a symbol every event of a non-constant channel is a level change (an HF toggle or a chip
 * boundary), so the level just toggles. Each step returns RD_EG_EDGE, or RD_EG_PACKET_END when the
 * symbol has no event left (the caller then ends the symbol). */
static inline uint8_t hf_step(rd_eg *g, const rd_program *p, rd_edge *e) {
    uint32_t t = g->hf_next;
    /* HF edges only while t + H <= floor(S_{k+1} / 65536): the last half period is whole */
    if ((int32_t)(g->end_tick - t) < (int32_t)p->hf_half)
        return RD_EG_PACKET_END;
    g->hf_next = t + p->hf_half;
    g->level ^= 1u;
    e->tick = t;
    e->level = g->level;
    return RD_EG_EDGE;
}

static RD_NOINLINE uint8_t chip_step(rd_eg *g, rd_edge *e) {
    const rd_symkind *d = g->k;
    if (g->chip >= d->chips)
        return RD_EG_PACKET_END;
    /* chip i offset floor(i P / c) = previous + q + carry of (i r mod c) */
    uint32_t f = (uint32_t)g->o_frac + d->q_frac;
    uint16_t acc = (uint16_t)(g->acc + d->r);
    if (acc >= d->chips) {
        acc = (uint16_t)(acc - d->chips);
        f++;
    }
    g->acc = acc;
    g->o_tick += d->q_tick + (f >> 16);
    g->o_frac = (uint16_t)f;
    g->chip++;
    g->level ^= 1u;
    e->tick = q16_tick(g->s_tick, g->s_frac, g->o_tick, g->o_frac);
    e->level = g->level;
    return RD_EG_EDGE;
}

/* Packet start and end, symbol ends: out of line, so that the HF fast path of rd_eg_next() needs
 * few registers (it runs in the AVR compare interrupt up to every H ticks). */
static RD_NOINLINE uint8_t next_slow(rd_eg *g, const rd_program *p, uint8_t ch, rd_edge *e) {
    for (;;) {
        if (g->state == EG_START) {
            g->sym = 0;
            uint8_t logical = begin_symbol(g, p);
            g->level = map_level(p, ch, logical);
            if (!p->mask[ch])
                g->state = EG_CONST;
            e->tick = g->s_tick; /* every packet's first edge is returned, changed or not */
            e->level = g->level;
            return RD_EG_EDGE;
        }
        if (g->state == EG_CONST) { /* nothing changes inside the packet: to its end */
            q16_add(&g->s_tick, &g->s_frac, p->pk_tick, p->pk_frac);
            g->sym = 0;
            g->state = EG_START;
            return RD_EG_PACKET_END;
        }
        /* an inner event of the current symbol, if it has one left */
        if (g->state == EG_HF && hf_step(g, p, e) == RD_EG_EDGE)
            return RD_EG_EDGE;
        if (g->state == EG_CARRIER && chip_step(g, e) == RD_EG_EDGE)
            return RD_EG_EDGE;
        /* the symbol is complete: S_{k+1} = S_k + P, exactly */
        q16_add(&g->s_tick, &g->s_frac, p->p_tick, p->p_frac);
        if (++g->sym == p->nsym) {
            g->sym = 0;
            g->state = EG_START;
            return RD_EG_PACKET_END;
        }
        uint8_t lvl = map_level(p, ch, begin_symbol(g, p));
        if (lvl != g->level) {
            g->level = lvl;
            e->tick = g->s_tick;
            e->level = lvl;
            return RD_EG_EDGE;
        }
        /* same level at the symbol start: next round takes its first inner event (or its end) */
    }
}

uint8_t rd_eg_next(rd_eg *g, const rd_program *p, uint8_t ch, rd_edge *e) {
    if (g->state == EG_HF) { /* the fastest path: HF symbols toggle every H ticks */
        uint32_t t = g->hf_next;
        if ((int32_t)(g->end_tick - t) >= (int32_t)p->hf_half) {
            g->hf_next = t + p->hf_half;
            g->level ^= 1u;
            e->tick = t;
            e->level = g->level;
            return RD_EG_EDGE;
        }
    } else if (g->state == EG_CARRIER && chip_step(g, e) == RD_EG_EDGE)
        return RD_EG_EDGE;
    return next_slow(g, p, ch, e);
}

uint16_t rd_eg_take_hf_run(rd_eg *g, const rd_program *p, uint16_t max) {
    if (g->state != EG_HF)
        return 0;
    /* toggle m (m = 0, 1, ...) at hf_next + m H exists while end_tick - (hf_next + m H) >= H */
    int32_t left = (int32_t)(g->end_tick - g->hf_next);
    if (left < (int32_t)p->hf_half)
        return 0;
    uint32_t n = (uint32_t)left / p->hf_half;
    if (n > max)
        n = max;
    g->hf_next += n * (uint32_t)p->hf_half;
    g->level ^= (uint8_t)(n & 1u);
    return (uint16_t)n;
}
