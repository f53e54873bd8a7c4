/* core_edges.h - edge-list helpers shared by the core unit tests: run a program's two channels
 * with the real generator, merge them into (tick, ring, dot) rows, and a literal, slow reference
 * of SPEC §4 to compare against. */
#ifndef RD_CORE_EDGES_H
#define RD_CORE_EDGES_H

#include <stdint.h>
#include <stdlib.h>

#include "edgegen.h"
#include "program.h"

/* One row: from `tick` on, the LEDs are ring, dot. Ticks are 64-bit (no wrap) here. */
typedef struct rd_row {
    uint64_t tick;
    uint8_t ring, dot;
} rd_row;

typedef struct rd_rows {
    rd_row *v;
    size_t n, cap;
} rd_rows;

static inline void rows_push(rd_rows *r, uint64_t tick, uint8_t ring, uint8_t dot) {
    if (r->n == r->cap) {
        r->cap = r->cap ? 2 * r->cap : 1024;
        r->v = (rd_row *)realloc(r->v, r->cap * sizeof *r->v);
        if (!r->v)
            abort();
    }
    r->v[r->n].tick = tick;
    r->v[r->n].ring = ring;
    r->v[r->n].dot = dot;
    r->n++;
}

/* Per-channel level changes: (tick, level), 64-bit ticks. */
typedef struct rd_chev {
    uint64_t *tick;
    uint8_t *level;
    size_t n, cap;
} rd_chev;

static inline void chev_push(rd_chev *c, uint64_t tick, uint8_t level) {
    if (c->n == c->cap) {
        c->cap = c->cap ? 2 * c->cap : 1024;
        c->tick = (uint64_t *)realloc(c->tick, c->cap * sizeof *c->tick);
        c->level = (uint8_t *)realloc(c->level, c->cap * sizeof *c->level);
        if (!c->tick || !c->level)
            abort();
    }
    c->tick[c->n] = tick;
    c->level[c->n] = level;
    c->n++;
}

/* Edges a generator returned at or before the tick of the previous one (must stay 0: a channel's
 * edges are strictly increasing, the compare unit can make only one edge per tick). */
static uint64_t rd_nonincreasing_edges __attribute__((unused));

/* Runs channel ch of p from tick 0 over `packets` packets with the real generator. Records every
 * returned edge (no-op edges included, so the caller sees packet starts) and returns the 64-bit
 * end tick. `packet_starts` (may be NULL) counts the edges returned first in a packet. */
static inline uint64_t run_channel(const rd_program *p, uint8_t ch, uint64_t packets, rd_chev *out,
                                   uint64_t *packet_starts) {
    rd_eg g;
    rd_edge e;
    uint64_t base = 0; /* 64-bit reconstruction of the wrapping 32-bit ticks */
    uint32_t last = 0;
    rd_eg_start(&g, 0);
    uint64_t done = 0;
    int expect_packet_start = 1;
    while (done < packets) {
        if (rd_eg_next(&g, p, ch, &e) == RD_EG_PACKET_END) {
            done++;
            expect_packet_start = 1;
            continue;
        }
        uint32_t step = (uint32_t)(e.tick - last);
        if (out->n && (step == 0 || step > 0x80000000u))
            rd_nonincreasing_edges++;
        base += step;
        last = e.tick;
        if (expect_packet_start && packet_starts)
            *packet_starts += 1;
        expect_packet_start = 0;
        chev_push(out, base, e.level);
    }
    base += (uint32_t)(rd_eg_boundary_tick(&g) - last);
    return base;
}

/* Merges the channels' events into rows: a row at tick 0 and at every tick where a level
 * changes, keeping rows with tick < end. */
static inline void merge_rows(const rd_chev *ring, const rd_chev *dot, uint64_t end,
                              rd_rows *rows) {
    size_t i = 0, j = 0;
    uint8_t r = 0, d = 0;
    int have = 0;
    while (i < ring->n || j < dot->n) {
        uint64_t t = UINT64_MAX;
        if (i < ring->n && ring->tick[i] < t)
            t = ring->tick[i];
        if (j < dot->n && dot->tick[j] < t)
            t = dot->tick[j];
        if (t >= end)
            break;
        uint8_t nr = r, nd = d;
        while (i < ring->n && ring->tick[i] == t)
            nr = ring->level[i++];
        while (j < dot->n && dot->tick[j] == t)
            nd = dot->level[j++];
        if (!have || nr != r || nd != d)
            rows_push(rows, t, nr, nd);
        have = 1;
        r = nr;
        d = nd;
    }
}

/* Rows of the real generator over `packets` packets; returns the end tick. */
static inline uint64_t generate_rows(const rd_program *p, uint64_t packets, rd_rows *rows) {
    rd_chev ring = {0}, dot = {0};
    uint64_t end_r = run_channel(p, RD_CH_RING, packets, &ring, NULL);
    uint64_t end_d = run_channel(p, RD_CH_DOT, packets, &dot, NULL);
    if (end_r != end_d)
        abort();
    merge_rows(&ring, &dot, end_r, rows);
    free(ring.tick);
    free(ring.level);
    free(dot.tick);
    free(dot.level);
    return end_r;
}

/* SPEC §4 written out literally with 64-bit products (valid while k P and i P fit in 64 bits):
 * the logical waveform of every symbol, mapped by the keys, then merged into rows. */
static inline uint64_t reference_rows(const rd_program *p, uint64_t packets, rd_rows *rows) {
    uint64_t P = ((uint64_t)p->p_tick << 16) | p->p_frac;
    uint64_t nsym = (uint64_t)p->nsym * packets;
    uint8_t r = 0, d = 0;
    int have = 0;
    for (uint64_t k = 0; k < nsym; k++) {
        const rd_symkind *kd = &p->kind[rd_program_kind_of(p, (uint8_t)(k % p->nsym))];
        uint64_t S = k * P, S1 = (k + 1) * P;
        /* candidate (tick, logical) changes inside this symbol */
        uint64_t count = kd->type == RD_KIND_CARRIER ? kd->chips : 1;
        for (uint64_t i = 0; i < count; i++) {
            uint64_t tick = (S + i * P / kd->chips) >> 16; /* tick(k, i) */
            uint8_t logical = kd->type == RD_KIND_HF ? 1 : (uint8_t)(kd->first ^ (i & 1));
            uint8_t nr = (uint8_t)((logical & p->mask[0]) ^ p->inv[0]);
            uint8_t nd = (uint8_t)((logical & p->mask[1]) ^ p->inv[1]);
            if (!have || nr != r || nd != d)
                rows_push(rows, tick, nr, nd);
            have = 1;
            r = nr;
            d = nd;
        }
        if (kd->type == RD_KIND_HF) {
            uint64_t t0 = S >> 16, t1 = S1 >> 16;
            uint8_t logical = 1;
            for (uint64_t t = t0 + p->hf_half; t + p->hf_half <= t1; t += p->hf_half) {
                logical ^= 1;
                uint8_t nr = (uint8_t)((logical & p->mask[0]) ^ p->inv[0]);
                uint8_t nd = (uint8_t)((logical & p->mask[1]) ^ p->inv[1]);
                if (nr != r || nd != d)
                    rows_push(rows, t, nr, nd);
                r = nr;
                d = nd;
            }
        }
    }
    return (nsym * P) >> 16;
}

#endif
