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
#include <avr/interrupt.h>
#include <avr/io.h>

#include "edge_arm.h"

#define RD_ARM_MARGIN 64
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
volatile uint32_t rd_avr_ovf_count; /* Timer1 overflows since start: tick bits 16..47 */

ISR(TIMER1_OVF_vect) {
    rd_avr_ovf_count++;
}

void rd_avr_now_parts(uint32_t *ovf, uint16_t *cnt) {
    uint16_t c = TCNT1;
    uint32_t o = rd_avr_ovf_count;
    if ((TIFR1 & _BV(TOV1)) && c < 0x8000u) /* overflow happened but its ISR has not run yet */
        o++;
    *ovf = o;
    *cnt = c;
}

uint32_t rd_avr_ticks_locked(void) {
    uint32_t o;
    uint16_t c;
    rd_avr_now_parts(&o, &c);
    return (o << 16) | c;
}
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

static void evaluate(uint8_t ch) {
    chan *c = &chans[ch];
    uint32_t now = 0;
    for (uint8_t guard = 0; guard < 4; guard++) {
        now = rd_avr_ticks_locked(); /* read just before deciding: RD_ARM_MARGIN covers the rest */
        int32_t d = (int32_t)(c->armed.tick - now);
        if (d < RD_ARM_MARGIN) {
            force_level(ch, c->armed.level);
            rd_avr_late_edges++;
            take_next(c, ch);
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

/* Compare-match interrupt of channel `ch` (a constant after inlining). Fast path: the armed edge
 * has just been made, and the prefetched one is armed from the counter's 16-bit distance to it,
 * without reading the 32-bit time; then the edge after it is fetched from the core. */
static inline __attribute__((always_inline)) void compare_isr(const uint8_t ch) {
    chan *c = &chans[ch];
    if (c->state == ST_ARMED) {
        uint16_t since = (uint16_t)(TCNT1 - (uint16_t)c->armed.tick);
        if (since < 0x4000u) { /* the match happened `since` ticks ago (a stale flag is >= 16384) */
            c->level = c->armed.level;
            if (c->next_valid) {
                uint32_t delta = c->next.tick - c->armed.tick;
                if (delta <= (uint32_t)RD_ARM_WINDOW && delta >= (uint32_t)since + RD_ARM_MARGIN) {
                    if (ch == RD_CH_RING)
                        OCR1A = (uint16_t)c->next.tick;
                    else
                        OCR1B = (uint16_t)c->next.tick;
                    set_mode(ch, c->next.level);
                    c->armed = c->next;
                    c->next = rd_avr_fetch_edge(ch);
                    return;
                }
            }
            take_next(c, ch);
        }
    }
    evaluate(ch);
    if (!c->next_valid) {
        c->next = rd_avr_fetch_edge(ch);
        c->next_valid = 1;
    }
}

ISR(TIMER1_COMPA_vect) {
    compare_isr(RD_CH_RING);
}

ISR(TIMER1_COMPB_vect) {
    compare_isr(RD_CH_DOT);
}

void rd_edge_start(void) {
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++) {
        chan *c = &chans[ch];
        uint8_t level = 0;
        c->next_valid = 0;
        take_next(c, ch);
        /* The edges at program tick 0 set the initial level before the timer runs. */
        for (uint8_t i = 0; i < 4 && c->armed.tick == RD_AVR_START_LEAD; i++) {
            level = c->armed.level;
            take_next(c, ch);
        }
        force_level(ch, level);
        c->next = rd_avr_fetch_edge(ch);
        c->next_valid = 1;
    }
    TIFR1 = _BV(TOV1) | _BV(OCF1A) | _BV(OCF1B); /* no stale flags (simavr: see main.c) */
    TCCR1B = _BV(CS10); /* timer tick 0; program tick 0 is timer tick RD_AVR_START_LEAD */
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++)
        evaluate(ch);
}
