/* edgegen.h - the exact, drift-free edge stream of one LED channel (SPEC §4).
 *
 * For symbol k with c_k chips, in Q16 ticks (P = symbol period):
 *     S_k = k P,   t(k, i) = S_k + floor(i P / c_k),   tick(k, i) = floor(t(k, i) / 65536)
 * HF symbols toggle at floor(S_k / 65536) + j H while that plus H is at most floor(S_{k+1} /
 * 65536).
 *
 * The generator keeps S_k as whole ticks (uint32, wrapping like the timer) plus a 16-bit fraction,
 * and adds P to it exactly at each symbol, so nothing is rounded and nothing accumulates. Chip
 * offsets floor(i P / c) are accumulated Bresenham-style from the program's precomputed
 * q = floor(P / c) and r = P mod c. Per edge there are only 32-bit additions and compares.
 *
 * One rd_eg walks one channel; the two channels of a beacon run independent generators over the
 * same program. rd_eg_next() returns either the next edge inside the current packet or "packet
 * ended"; the caller then decides which program the next packet uses (same one: just call again;
 * another one: rd_eg_restart() first, so the new program's tick 0 is the old packet's end tick).
 * The first edge of every packet is always returned, even when the level does not change (a no-op
 * edge), so a call never looks further ahead than one packet and constant channels still hand the
 * caller a packet boundary.
 */
#ifndef RD_EDGEGEN_H
#define RD_EDGEGEN_H

#include <stdint.h>

#include "port.h"
#include "program.h"

typedef struct rd_eg {
    uint32_t s_tick;     /* S_k of the current symbol, whole ticks (wrapping) */
    uint32_t o_tick;     /* offset of the next chip boundary, floor(i P / c), whole ticks */
    uint32_t end_tick;   /* HF symbols: floor(S_{k+1} / 65536) */
    uint32_t hf_next;    /* HF symbols: tick of the next toggle */
    uint16_t s_frac;     /* fraction of S_k (2^-16 tick) */
    uint16_t o_frac;     /* fraction of the chip offset */
    uint16_t acc;        /* i r mod c */
    uint16_t chip;       /* index of the next chip boundary within the symbol */
    const rd_symkind *k; /* kind of the current symbol */
    uint8_t sym;         /* symbol index within the packet */
    uint8_t state;       /* internal */
    uint8_t level;       /* level of the channel after the last returned edge */
} rd_eg;

enum { RD_EG_PACKET_END = 0, RD_EG_EDGE = 1 };

/* Positions g at the start of a packet whose S_0 is exactly `tick0` (fraction 0). */
void rd_eg_start(rd_eg *g, uint32_t tick0);

/* After RD_EG_PACKET_END: makes the next packet start a new program at the boundary tick
 * (drops the fractional part of the boundary time, SPEC §4 last paragraph). */
void rd_eg_restart(rd_eg *g);

/* Next event of channel `ch` (RD_CH_RING / RD_CH_DOT) under program p. Returns RD_EG_EDGE with *e
 * filled, or RD_EG_PACKET_END when the current packet is complete (g is then at the boundary). */
uint8_t rd_eg_next(rd_eg *g, const rd_program *p, uint8_t ch, rd_edge *e);

/* Right after rd_eg_next() returned an edge: the number n of further HF toggles that follow it
 * inside the current HF symbol, each p->hf_half ticks after the previous one, levels alternating
 * (0 when the current symbol is not HF). The generator is advanced past them (as if rd_eg_next()
 * had been called n more times), so the next rd_eg_next() returns the event after the run. A run
 * never crosses a symbol end; n is at most `max`. O(1): one division per call. */
uint16_t rd_eg_take_hf_run(rd_eg *g, const rd_program *p, uint16_t max);

/* Before the first call and after RD_EG_PACKET_END: the tick at which the next packet starts. */
static inline uint32_t rd_eg_boundary_tick(const rd_eg *g) {
    return g->s_tick;
}

#endif
