/* edge_arm.c - turns the core's edge list into Timer1 output-compare events.
 *
 * Per channel one edge is armed (or waiting) and one more is prefetched, so the interrupt that
 * follows an edge arms the next one at once and computes the one after afterwards.
 *
 * Arming rule, with d = edge tick - now (32-bit wrapping difference):
 *   d <  RD_ARM_MARGIN          the edge is due: force it now (FOC1x) and count it as late;
 *   d <= RD_ARM_WINDOW (49152)  arm: OCR1x = low 16 bits of the tick, compare mode = its level;
 *   d >  RD_ARM_WINDOW          wait: OCR1x = now + 32768 with the compare mode equal to the
 *                               present level (a match changes nothing) and look again then.
 * A 16-bit compare register can only say "the next time the counter reads x", so an edge further
 * away than one counter period is armed only once it lies inside the window; the wake-ups every
 * 32768 ticks guarantee it is seen there with at least 16384 ticks to spare.
 */
#include <avr/io.h>

#include "edge_arm.h"

#define RD_ARM_MARGIN 48
#define RD_ARM_WINDOW 49152L
#define RD_WAKE_STEP 32768u

enum { ST_WAIT = 0, ST_ARMED = 1 };

typedef struct chan {
    rd_edge armed;      /* edge in the compare unit (ST_ARMED) or waiting for the window */
    rd_edge next;       /* the one after it */
    uint8_t next_valid; /* 0 until the interrupt has fetched `next` */
    uint8_t state;
    uint8_t level; /* present output level */
} chan;

static chan chans[RD_CHANNELS];
volatile uint16_t rd_avr_late_edges;

/* Compare output mode bits in TCCR1A: 10 = clear on match, 11 = set on match. */
static const uint8_t com_mask[RD_CHANNELS] = {_BV(COM1A1) | _BV(COM1A0), _BV(COM1B1) | _BV(COM1B0)};
static const uint8_t com_set[RD_CHANNELS] = {_BV(COM1A1) | _BV(COM1A0), _BV(COM1B1) | _BV(COM1B0)};
static const uint8_t com_clear[RD_CHANNELS] = {_BV(COM1A1), _BV(COM1B1)};

static inline void set_mode(uint8_t ch, uint8_t level) {
    TCCR1A = (uint8_t)((TCCR1A & (uint8_t)~com_mask[ch]) | (level ? com_set[ch] : com_clear[ch]));
}

/* The 16-bit write goes through TEMP, so no intermediate value can match. A flag left by a
 * match of the previous value is harmless: the interrupt then finds its edge not yet due and
 * re-evaluates. (TIFR1 is not written here: simavr 1.6 clears every Timer1 flag on any TIFR1
 * write, which would lose the other channel's pending match and overflows.) */
static inline void set_compare(uint8_t ch, uint16_t value) {
    if (ch == RD_CH_RING)
        OCR1A = value;
    else
        OCR1B = value;
}

/* Force the output to `level` now: compare mode to the level, then a forced compare match. */
static void force_level(uint8_t ch, uint8_t level) {
    set_mode(ch, level);
    TCCR1C = ch == RD_CH_RING ? _BV(FOC1A) : _BV(FOC1B);
    chans[ch].level = level;
}

static void take_next(chan *c, uint8_t ch) {
    c->armed = c->next_valid ? c->next : rd_avr_fetch_edge(ch);
    c->next_valid = 0;
}

static void evaluate(uint8_t ch, uint32_t now) {
    chan *c = &chans[ch];
    for (uint8_t guard = 0; guard < 4; guard++) {
        int32_t d = (int32_t)(c->armed.tick - now);
        if (d < RD_ARM_MARGIN) {
            force_level(ch, c->armed.level);
            rd_avr_late_edges++;
            take_next(c, ch);
            now = rd_avr_ticks_locked();
            continue;
        }
        if (d <= RD_ARM_WINDOW) {
            set_compare(ch, (uint16_t)c->armed.tick);
            set_mode(ch, c->armed.level);
            c->state = ST_ARMED;
        } else {
            set_compare(ch, (uint16_t)(now + RD_WAKE_STEP));
            set_mode(ch, c->level);
            c->state = ST_WAIT;
        }
        return;
    }
    /* The core keeps producing edges in the past: wait half a counter period and retry. */
    set_compare(ch, (uint16_t)(now + RD_WAKE_STEP));
    set_mode(ch, c->level);
    c->state = ST_WAIT;
}

void rd_edge_compare_isr(uint8_t ch, uint32_t now) {
    chan *c = &chans[ch];
    if (c->state == ST_ARMED && (int32_t)(now - c->armed.tick) >= 0) {
        c->level = c->armed.level; /* the hardware made this edge at c->armed.tick */
        take_next(c, ch);
    }
    evaluate(ch, now);
    if (!c->next_valid) {
        c->next = rd_avr_fetch_edge(ch);
        c->next_valid = 1;
    }
}

void rd_edge_start(void) {
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++) {
        chan *c = &chans[ch];
        uint8_t level = 0;
        c->next_valid = 0;
        take_next(c, ch);
        /* Edges at the program's first ticks set the initial level before the timer runs. */
        for (uint8_t i = 0; i < 4 && (int32_t)c->armed.tick < RD_ARM_MARGIN; i++) {
            level = c->armed.level;
            take_next(c, ch);
        }
        force_level(ch, level);
        c->next = rd_avr_fetch_edge(ch);
        c->next_valid = 1;
    }
    TCCR1B = _BV(CS10); /* tick 0 */
    uint32_t now = rd_avr_ticks_locked();
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++)
        evaluate(ch, now);
}
