/* edge_arm.c - turns the core's edge list into Timer1 output-compare events.
 *
 * Per channel the list comes as items (rd_avr_item): an edge followed by a run of n HF toggles,
 * H ticks apart. One item is current (its edge or run toggle is armed, or waiting) and one more is
 * prefetched.
 *
 * Two kinds of interrupt handler share the work:
 *  - The compare interrupts (TIMER1_COMPA/COMPB) never call the core. Their assembly fast path
 *    arms, right after a match, the next toggle of the run (OCR1x += H, compare mode flipped) or
 *    the prefetched item; everything else goes to a short C part that defers to the worker.
 *  - The edge worker (TIMER0_COMPA, used as a software interrupt) refills the prefetched items
 *    from the core with interrupts enabled, so a long core call (a symbol or packet boundary, a
 *    program switch) never delays the other channel's toggles, and applies the arming rule for
 *    the compare interrupts. It never runs nested in itself, so the core has one caller at a time
 *    (app.h).
 *
 * Arming rule, with d = edge tick - now (32-bit wrapping difference):
 *   d <  RD_ARM_MARGIN          the edge is due: force it now (FOC1x) and count it as late;
 *   d <= RD_ARM_WINDOW (49152)  arm: OCR1x = low 16 bits of the tick, compare mode = its level;
 *   d >  RD_ARM_WINDOW          wait: OCR1x = now + 32768 with the compare mode equal to the
 *                               present level (a match changes nothing) and look again then.
 * A 16-bit compare register can only say "the next time the counter reads x", so an edge further
 * away than one counter period is armed only once it lies inside the window; the wake-ups every
 * 32768 ticks guarantee it is seen there with at least 16384 ticks to spare. The fast path arms
 * the next edge directly from the match of the previous one when it is still at least
 * RD_ARM_MARGIN ahead and at most RD_ARM_WINDOW after it; otherwise the rule above decides.
 *
 * Timer1's 16-bit registers go through the shared TEMP byte and TCCR1A is read-modify-written by
 * both channels: they are only accessed with interrupts disabled (the worker enables interrupts
 * only around the core call and its own bookkeeping).
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <stddef.h>

#include "edge_arm.h"

#define RD_ARM_MARGIN 64
#define RD_ARM_WINDOW 49152L
#define RD_WAKE_STEP 32768u
/* Lead of the toggle armed after a late skip: more than the rest of that pass with interrupts
 * disabled (about 300 cycles). */
#define RD_SKIP_LEAD 512

/* Channel states: the current edge is waiting for the window, armed in the compare unit, or there
 * is none (the worker has not delivered the next item yet). */
enum { ST_WAIT = 0, ST_ARMED = 1, ST_EMPTY = 2 };

typedef struct chan {
    uint32_t tick;   /* the current edge (ST_WAIT, ST_ARMED) */
    uint16_t run;    /* HF toggles still to follow it, `half` ticks apart */
    uint16_t half;   /* H of the current run */
    uint8_t alevel;  /* level the current edge sets */
    uint8_t state;   /* ST_* */
    uint8_t level;   /* present output level */
    uint8_t next_ok; /* `next` holds the prefetched item */
    uint16_t link; /* next.edge.tick - last edge of the current item, if <= RD_ARM_WINDOW; else 0 */
    rd_avr_item next;      /* the item after the current one */
    volatile uint8_t eval; /* the worker is to apply the arming rule (ST_WAIT, ST_EMPTY) */
} chan;

static chan chans[RD_CHANNELS];
static volatile uint8_t worker_busy; /* the worker runs or has been requested */
volatile uint32_t rd_avr_ovf_count;  /* Timer1 overflows since start: tick bits 16..47 */

/* TIMER1_OVF: rd_avr_ovf_count++ in one register (about 25 cycles instead of 60: it can delay an
 * LED compare interrupt). */
__asm__(".section .text.__vector_13,\"ax\",@progbits\n\t"
        ".global __vector_13\n\t"
        ".type __vector_13, @function\n"
        "__vector_13:\n\t"
        "push r24\n\t"
        "in r24, __SREG__\n\t"
        "push r24\n\t"
        "lds r24, rd_avr_ovf_count\n\t"
        "inc r24\n\t"
        "sts rd_avr_ovf_count, r24\n\t"
        "brne 1f\n\t"
        "lds r24, rd_avr_ovf_count+1\n\t"
        "inc r24\n\t"
        "sts rd_avr_ovf_count+1, r24\n\t"
        "brne 1f\n\t"
        "lds r24, rd_avr_ovf_count+2\n\t"
        "inc r24\n\t"
        "sts rd_avr_ovf_count+2, r24\n\t"
        "brne 1f\n\t"
        "lds r24, rd_avr_ovf_count+3\n\t"
        "inc r24\n\t"
        "sts rd_avr_ovf_count+3, r24\n"
        "1:\n\t"
        "pop r24\n\t"
        "out __SREG__, r24\n\t"
        "pop r24\n\t"
        "reti\n\t"
        ".size __vector_13, .-__vector_13\n\t"
        ".text\n\t");

static inline __attribute__((always_inline)) void now_parts(uint32_t *ovf, uint16_t *cnt) {
    uint16_t c = TCNT1;
    uint32_t o = rd_avr_ovf_count;
    if ((TIFR1 & _BV(TOV1)) && c < 0x8000u) /* overflow happened but its ISR has not run yet */
        o++;
    *ovf = o;
    *cnt = c;
}

static inline __attribute__((always_inline)) uint32_t ticks_now(void) {
    uint32_t o;
    uint16_t c;
    now_parts(&o, &c);
    return (o << 16) | c;
}

void rd_avr_now_parts(uint32_t *ovf, uint16_t *cnt) {
    now_parts(ovf, cnt);
}

uint32_t rd_avr_ticks_locked(void) {
    return ticks_now();
}
volatile uint16_t rd_avr_late_edges;

/* Compare output mode bits in TCCR1A: 10 = clear on match, 11 = set on match. */
static const uint8_t com_mask[RD_CHANNELS] = {_BV(COM1A1) | _BV(COM1A0), _BV(COM1B1) | _BV(COM1B0)};
static const uint8_t com_set[RD_CHANNELS] = {_BV(COM1A1) | _BV(COM1A0), _BV(COM1B1) | _BV(COM1B0)};
static const uint8_t com_clear[RD_CHANNELS] = {_BV(COM1A1), _BV(COM1B1)};

static inline __attribute__((always_inline)) void set_mode(uint8_t ch, uint8_t level) {
    TCCR1A = (uint8_t)((TCCR1A & (uint8_t)~com_mask[ch]) | (level ? com_set[ch] : com_clear[ch]));
}

/* The 16-bit write goes through TEMP, so no intermediate value can match. A flag left by a
 * match of the previous value is harmless: the interrupt then finds its edge not yet due and
 * re-evaluates. (TIFR1 is not written here: simavr 1.6 clears every Timer1 flag on any TIFR1
 * write, which would lose the other channel's pending match and overflows.) */
static inline __attribute__((always_inline)) void set_compare(uint8_t ch, uint16_t value) {
    if (ch == RD_CH_RING)
        OCR1A = value;
    else
        OCR1B = value;
}

/* Force the output to `level` now: compare mode to the level, then a forced compare match. */
static inline __attribute__((always_inline)) void force_level(uint8_t ch, uint8_t level) {
    set_mode(ch, level);
    TCCR1C = ch == RD_CH_RING ? _BV(FOC1A) : _BV(FOC1B);
    chans[ch].level = level;
}

/* Requests the worker (interrupts disabled): Timer0 (free-running at clk/8) matches OCR0A two
 * counts from now; its interrupt is enabled only while a request is open. */
static inline __attribute__((always_inline)) void request_worker(void) {
    if (!worker_busy) {
        worker_busy = 1;
        OCR0A = (uint8_t)(TCNT0 + 2u);
        TIMSK0 = _BV(OCIE0A);
    }
}

static inline __attribute__((always_inline)) void load(chan *c, const rd_avr_item *it) {
    c->tick = it->edge.tick;
    c->alevel = it->edge.level;
    c->run = it->run;
    c->half = it->half;
}

/* The current edge has been made: the next one becomes current (a run toggle or the prefetched
 * item). Returns 0 when there is none yet (ST_EMPTY until the worker delivers it). */
static inline __attribute__((always_inline)) uint8_t advance(chan *c) {
    if (c->run) {
        c->run--;
        c->tick += c->half;
        c->alevel ^= 1u;
        return 1;
    }
    request_worker();
    if (c->next_ok) {
        load(c, &c->next);
        c->next_ok = 0;
        return 1;
    }
    c->state = ST_EMPTY;
    return 0;
}

/* Late inside a run (called and returning with interrupts disabled): the current toggle becomes
 * the last one due, so that forcing it gives the level the run has now, and then as many toggle
 * pairs as fall within RD_SKIP_LEAD of a fresh clock are dropped (the level stays right), so the
 * toggle after it can still be armed once this pass is over. The arithmetic (a division of about
 * 700 cycles, longer than an HF half period: H may be 400) runs with interrupts enabled: held off,
 * the other channel's run would go late in turn and the two would keep each other late until their
 * runs end. That is safe because this channel is not armed (its compare interrupt then leaves
 * tick, run and alevel alone) and the worker never nests; TCNT1 is read with interrupts disabled
 * (TEMP). Only the worker gets here: rd_edge_start() evaluates RD_AVR_START_LEAD ticks before the
 * first edge. */
static __attribute__((noinline)) void skip_late_toggles(chan *c, uint32_t now) {
    uint32_t tick = c->tick;
    uint16_t run = c->run, half = c->half;
    uint8_t level = c->alevel;
    sei();
    uint32_t s = ((uint32_t)(now + RD_ARM_MARGIN - tick) - 1u) / half;
    if (s > run)
        s = run;
    level ^= (uint8_t)(s & 1u);
    tick += s * half;
    cli();
    now = ticks_now();
    sei();
    while (s + 2u <= run && (int32_t)(tick + half - now) < RD_SKIP_LEAD) {
        s += 2u;
        tick += 2u * half;
    }
    cli();
    c->tick = tick;
    c->run = (uint16_t)(run - s);
    c->alevel = level;
}

/* Applies the arming rule to the current edge of channel `ch` (interrupts disabled). */
static inline __attribute__((always_inline)) void evaluate(const uint8_t ch) {
    chan *c = &chans[ch];
    for (uint8_t guard = 0; guard < 4 && c->state != ST_EMPTY; guard++) {
        uint32_t now = ticks_now(); /* read just before deciding: RD_ARM_MARGIN covers the rest */
        int32_t d = (int32_t)(c->tick - now);
        if (d < RD_ARM_MARGIN) {
            if (c->run) /* late inside a run: skip to its last due toggle at once */
                skip_late_toggles(c, now);
            force_level(ch, c->alevel);
            rd_avr_late_edges++;
            advance(c);
            continue;
        }
        if (d <= RD_ARM_WINDOW) {
            set_compare(ch, (uint16_t)c->tick);
            set_mode(ch, c->alevel);
            c->state = ST_ARMED;
            return;
        }
        break;
    }
    /* Too far ahead, no edge yet, or the list keeps producing edges in the past: wait half a
     * counter period (the compare changes nothing) and look again. */
    set_compare(ch, (uint16_t)(ticks_now() + RD_WAKE_STEP));
    set_mode(ch, c->level);
    if (c->state != ST_EMPTY)
        c->state = ST_WAIT;
}

/* The C part of a compare interrupt (channel `ch`, a constant after inlining): every case the
 * assembly fast path below does not take, kept short because it delays the other channel. If the
 * armed edge has matched, the next edge becomes current (advance); the arming rule itself is left
 * to the worker (`eval`), which applies it with interrupts disabled for a few dozen cycles only.
 * The edges this defers are far away (waiting edges, items more than RD_ARM_WINDOW after the
 * previous edge) or already late. A stale flag (since >= 16384) leaves the armed edge as it is. */
static inline __attribute__((always_inline)) void compare_isr(const uint8_t ch) {
    chan *c = &chans[ch];
    if (c->state == ST_ARMED) {
        uint16_t since = (uint16_t)(TCNT1 - (uint16_t)c->tick);
        if (since >= 0x4000u)
            return;
        c->level = c->alevel;
        advance(c);
    }
    if (c->state != ST_EMPTY)
        c->state = ST_WAIT;
    c->eval = 1;
    request_worker();
}

void __vector_compa_c(void) __attribute__((signal, used, externally_visible));
void __vector_compa_c(void) {
    compare_isr(RD_CH_RING);
}

void __vector_compb_c(void) __attribute__((signal, used, externally_visible));
void __vector_compb_c(void) {
    compare_isr(RD_CH_DOT);
}

/* The compare vectors: the fast paths of compare_isr() in assembly, 8 registers and no call (a
 * C handler would save every call-clobbered register). After the match of the armed edge, if the
 * next edge is still at least RD_ARM_MARGIN ahead, it is armed at once:
 *   - a run toggle: step H, level flipped, run - 1;
 *   - at the end of a run, the prefetched item when the worker has linked it (`link`: its distance
 *     from the run's last toggle, <= RD_ARM_WINDOW): its level, run and H; the worker is requested.
 * Then tick += step, OCR1x = tick, compare mode = the new level. Anything else restores the
 * registers and jumps to the C handler. r1 is not assumed to be zero (an interrupt may fall
 * inside a mul); the T flag marks the item case (SREG is restored). Top-level assembly: fixed
 * struct offsets (checked below) and ATmega328P data addresses (TCNT1 0x84, OCR1A 0x88, OCR1B
 * 0x8A, TCCR1A 0x80, TCNT0 0x46, OCR0A 0x47, TIMSK0 0x6E). */
#define RD_S(x) #x
#define RD_XS(x) RD_S(x)
#define RD_CHAN_SIZE 24
#define RD_ST_ARMED 1
#define OFF_TICK 0
#define OFF_RUN 4
#define OFF_HALF 6
#define OFF_ALEVEL 8
#define OFF_STATE 9
#define OFF_LEVEL 10
#define OFF_NEXT_OK 11
#define OFF_LINK 12
#define OFF_NLEVEL 18
#define OFF_NRUN 19
#define OFF_NHALF 21
#define RD_CHECK(name, cond) typedef char rd_check_##name[(cond) ? 1 : -1]
RD_CHECK(size, sizeof(chan) == RD_CHAN_SIZE);
RD_CHECK(armed, ST_ARMED == RD_ST_ARMED);
RD_CHECK(tick, offsetof(chan, tick) == OFF_TICK);
RD_CHECK(run, offsetof(chan, run) == OFF_RUN);
RD_CHECK(half, offsetof(chan, half) == OFF_HALF);
RD_CHECK(alevel, offsetof(chan, alevel) == OFF_ALEVEL);
RD_CHECK(state, offsetof(chan, state) == OFF_STATE);
RD_CHECK(level, offsetof(chan, level) == OFF_LEVEL);
RD_CHECK(next_ok, offsetof(chan, next_ok) == OFF_NEXT_OK);
RD_CHECK(link, offsetof(chan, link) == OFF_LINK);
RD_CHECK(nlevel, offsetof(chan, next.edge.level) == OFF_NLEVEL);
RD_CHECK(nrun, offsetof(chan, next.run) == OFF_NRUN);
RD_CHECK(nhalf, offsetof(chan, next.half) == OFF_NHALF);

// clang-format off
#define RD_CH(ch, off) "chans+(" #ch "*" RD_XS(RD_CHAN_SIZE) "+" RD_XS(off) ")"
#define RD_RUN_VECTOR(vect, ch, ocrl, ocrh, com0, slow)                                               \
    ".section .text." #vect ",\"ax\",@progbits\n\t"                                                   \
    ".global " #vect "\n\t"                                                                           \
    ".type " #vect ", @function\n"                                                                    \
    #vect ":\n\t"                                                                                     \
    "push r24" "\n\t"                                                                                 \
    "in r24, __SREG__" "\n\t"                                                                         \
    "push r24" "\n\t"                                                                                 \
    "push r25" "\n\t"                                                                                 \
    "push r26" "\n\t"                                                                                 \
    "push r27" "\n\t"                                                                                 \
    "push r30" "\n\t"                                                                                 \
    "push r31" "\n\t"                                                                                 \
    "push r18" "\n\t"                                                                                 \
    "push r19" "\n\t"                                                                                 \
    "lds r24, " RD_CH(ch, OFF_STATE) "\n\t"                                                           \
    "cpi r24, " RD_XS(RD_ST_ARMED) "\n\t"                                                             \
    "brne 1f" "\n\t"                                                                                  \
    "lds r18, " RD_CH(ch, OFF_ALEVEL) "\n\t" /* r18: the level after the next edge */                 \
    "lds r26, " RD_CH(ch, OFF_RUN) "\n\t" /* r27:r26: run after the next edge */                      \
    "lds r27, " RD_CH(ch, OFF_RUN) "+1" "\n\t"                                                        \
    "sbiw r26, 0" "\n\t"                                                                              \
    "breq 4f" "\n\t"                                                                                  \
    "lds r30, " RD_CH(ch, OFF_HALF) "\n\t" /* run toggle: step H, level flipped */                    \
    "lds r31, " RD_CH(ch, OFF_HALF) "+1" "\n\t"                                                       \
    "ldi r24, 1" "\n\t"                                                                               \
    "eor r18, r24" "\n\t"                                                                             \
    "sbiw r26, 1" "\n\t"                                                                              \
    "clt" "\n\t"                                                                                      \
    "rjmp 5f" "\n\t"                                                                                  \
    "4: lds r24, " RD_CH(ch, OFF_NEXT_OK) "\n\t" /* end of the run: the prefetched item, if linked */ \
    "tst r24" "\n\t"                                                                                  \
    "breq 1f" "\n\t"                                                                                  \
    "lds r30, " RD_CH(ch, OFF_LINK) "\n\t"                                                            \
    "lds r31, " RD_CH(ch, OFF_LINK) "+1" "\n\t"                                                       \
    "sbiw r30, 0" "\n\t"                                                                              \
    "breq 1f" "\n\t"                                                                                  \
    "lds r18, " RD_CH(ch, OFF_NLEVEL) "\n\t"                                                          \
    "lds r26, " RD_CH(ch, OFF_NRUN) "\n\t"                                                            \
    "lds r27, " RD_CH(ch, OFF_NRUN) "+1" "\n\t"                                                       \
    "set" "\n\t"                                                                                      \
    "5: lds r24, 0x84" "\n\t" /* since = TCNT1 - tick (low byte first) */                             \
    "lds r25, 0x85" "\n\t"                                                                            \
    "lds r19, " RD_CH(ch, OFF_TICK) "\n\t"                                                            \
    "sub r24, r19" "\n\t"                                                                             \
    "lds r19, " RD_CH(ch, OFF_TICK) "+1" "\n\t"                                                       \
    "sbc r25, r19" "\n\t"                                                                             \
    "cpi r25, 0x40" "\n\t" /* since >= 0x4000: a stale flag */                                        \
    "brsh 1f" "\n\t"                                                                                  \
    "subi r24, lo8(-" RD_XS(RD_ARM_MARGIN) ")" "\n\t"                                                 \
    "sbci r25, hi8(-" RD_XS(RD_ARM_MARGIN) ")" "\n\t"                                                 \
    "cp r30, r24" "\n\t" /* step < since + margin: too late here */                                   \
    "cpc r31, r25" "\n\t"                                                                             \
    "brlo 1f" "\n\t"                                                                                  \
    "rjmp 8f" "\n\t"                                                                                  \
    "1: pop r19" "\n\t" /* anything else: the C part */                                               \
    "pop r18" "\n\t"                                                                                  \
    "pop r31" "\n\t"                                                                                  \
    "pop r30" "\n\t"                                                                                  \
    "pop r27" "\n\t"                                                                                  \
    "pop r26" "\n\t"                                                                                  \
    "pop r25" "\n\t"                                                                                  \
    "pop r24" "\n\t"                                                                                  \
    "out __SREG__, r24" "\n\t"                                                                        \
    "pop r24" "\n\t"                                                                                  \
    "jmp " #slow "\n\t"                                                                               \
    "8: lds r24, " RD_CH(ch, OFF_ALEVEL) "\n\t" /* commit: the edge just made */                      \
    "sts " RD_CH(ch, OFF_LEVEL) ", r24" "\n\t"                                                        \
    "sts " RD_CH(ch, OFF_ALEVEL) ", r18" "\n\t"                                                       \
    "sts " RD_CH(ch, OFF_RUN) "+1, r27" "\n\t"                                                        \
    "sts " RD_CH(ch, OFF_RUN) ", r26" "\n\t"                                                          \
    "brtc 6f" "\n\t"                                                                                  \
    "lds r24, " RD_CH(ch, OFF_NHALF) "\n\t" /* the item is taken: its H, worker request */            \
    "sts " RD_CH(ch, OFF_HALF) ", r24" "\n\t"                                                         \
    "lds r24, " RD_CH(ch, OFF_NHALF) "+1" "\n\t"                                                      \
    "sts " RD_CH(ch, OFF_HALF) "+1, r24" "\n\t"                                                       \
    "ldi r24, 0" "\n\t"                                                                               \
    "sts " RD_CH(ch, OFF_NEXT_OK) ", r24" "\n\t"                                                      \
    "lds r24, worker_busy" "\n\t"                                                                     \
    "tst r24" "\n\t"                                                                                  \
    "brne 6f" "\n\t"                                                                                  \
    "ldi r24, 1" "\n\t"                                                                               \
    "sts worker_busy, r24" "\n\t"                                                                     \
    "lds r24, 0x46" "\n\t" /* OCR0A = TCNT0 + 2, TIMSK0 = OCIE0A */                                   \
    "subi r24, -2" "\n\t"                                                                             \
    "sts 0x47, r24" "\n\t"                                                                            \
    "ldi r24, 0x02" "\n\t"                                                                            \
    "sts 0x6e, r24" "\n\t"                                                                            \
    "6: lds r26, " RD_CH(ch, OFF_TICK) "\n\t" /* tick += step */                                      \
    "lds r27, " RD_CH(ch, OFF_TICK) "+1" "\n\t"                                                       \
    "add r26, r30" "\n\t"                                                                             \
    "adc r27, r31" "\n\t"                                                                             \
    "lds r30, " RD_CH(ch, OFF_TICK) "+2" "\n\t"                                                       \
    "lds r31, " RD_CH(ch, OFF_TICK) "+3" "\n\t"                                                       \
    "brcc 2f" "\n\t"                                                                                  \
    "adiw r30, 1" "\n\t"                                                                              \
    "2: sts " RD_CH(ch, OFF_TICK) ", r26" "\n\t"                                                      \
    "sts " RD_CH(ch, OFF_TICK) "+1, r27" "\n\t"                                                       \
    "sts " RD_CH(ch, OFF_TICK) "+2, r30" "\n\t"                                                       \
    "sts " RD_CH(ch, OFF_TICK) "+3, r31" "\n\t"                                                       \
    "sts " #ocrh ", r27" "\n\t" /* OCR1x = tick: high byte first (TEMP) */                            \
    "sts " #ocrl ", r26" "\n\t"                                                                       \
    "lds r25, 0x80" "\n\t" /* TCCR1A: set on match if r18, else clear */                              \
    "andi r25, ~" #com0 "\n\t"                                                                        \
    "sbrc r18, 0" "\n\t"                                                                              \
    "ori r25, " #com0 "\n\t"                                                                          \
    "sts 0x80, r25" "\n\t"                                                                            \
    "pop r19" "\n\t"                                                                                  \
    "pop r18" "\n\t"                                                                                  \
    "pop r31" "\n\t"                                                                                  \
    "pop r30" "\n\t"                                                                                  \
    "pop r27" "\n\t"                                                                                  \
    "pop r26" "\n\t"                                                                                  \
    "pop r25" "\n\t"                                                                                  \
    "pop r24" "\n\t"                                                                                  \
    "out __SREG__, r24" "\n\t"                                                                        \
    "pop r24" "\n\t"                                                                                  \
    "reti" "\n\t"                                                                                     \
    ".size " #vect ", .-" #vect "\n\t"                                                                \
    ".text\n\t"

__asm__(RD_RUN_VECTOR(__vector_11, 0, 0x88, 0x89, 0x40, __vector_compa_c)
        RD_RUN_VECTOR(__vector_12, 1, 0x8a, 0x8b, 0x10, __vector_compb_c));
// clang-format on

/* Link of item `it` for the fast path: its distance from the last edge of the current item
 * (tick + run H, invariant while the run is consumed), if it lies within the window; else 0. */
static uint16_t link_of(uint32_t tick, uint16_t run, uint16_t half, const rd_avr_item *it) {
    uint32_t d = it->edge.tick - (tick + (uint32_t)run * half);
    return d <= (uint32_t)RD_ARM_WINDOW ? (uint16_t)d : 0u;
}

static __attribute__((noinline)) void evaluate_any(uint8_t ch) {
    if (ch == RD_CH_RING)
        evaluate(RD_CH_RING);
    else
        evaluate(RD_CH_DOT);
}

/* The worker: fetches missing prefetched items from the core with interrupts enabled (compare
 * interrupts keep running meanwhile, and its own locked sections are a few dozen cycles), and arms
 * a channel that ran out of edges. While a channel's next_ok is 0 no interrupt reads its `next` or
 * replaces its current item (it can only consume the current run or go ST_EMPTY), so `next` and
 * `link` are written with interrupts enabled and published by the one-byte next_ok. */
static __attribute__((noinline)) void worker_fill(void) {
    for (;;) {
        uint8_t ch;
        for (ch = 0; ch < RD_CHANNELS; ch++)
            if (chans[ch].eval) {
                cli();
                chans[ch].eval = 0;
                evaluate_any(ch);
                sei();
            }
        if (!chans[RD_CH_RING].next_ok)
            ch = RD_CH_RING;
        else if (!chans[RD_CH_DOT].next_ok)
            ch = RD_CH_DOT;
        else
            return;
        chan *c = &chans[ch];
        rd_avr_item it = rd_avr_fetch_item(ch);
        cli();
        uint32_t tick = c->tick;
        uint16_t run = c->run, half = c->half;
        sei();
        c->next = it;
        c->link = link_of(tick, run, half, &it);
        cli();
        c->next_ok = 1;
        if (c->state == ST_EMPTY) {
            c->state = ST_WAIT;
            advance(c);
            evaluate_any(ch);
        }
        sei();
    }
}

/* The loop lives in worker_fill(), so this handler saves only the call-clobbered registers and
 * its locked exit (final check, worker_busy = 0, restore, reti) stays short. */
ISR(TIMER0_COMPA_vect, ISR_NOBLOCK) {
    TIMSK0 = 0; /* interrupts are on from the first instruction: the request is closed at once */
    for (;;) {
        worker_fill();
        cli(); /* a request made after this check sees worker_busy = 0 */
        if (chans[RD_CH_RING].next_ok && chans[RD_CH_DOT].next_ok && !chans[RD_CH_RING].eval &&
            !chans[RD_CH_DOT].eval)
            break;
        sei();
    }
    worker_busy = 0;
}

static void refill(uint8_t ch) {
    chan *c = &chans[ch];
    if (!c->next_ok) {
        c->next = rd_avr_fetch_item(ch);
        c->link = link_of(c->tick, c->run, c->half, &c->next);
        c->next_ok = 1;
    }
}

void rd_edge_start(void) {
    /* Timer0 free-running at clk/8: only its compare A interrupt (the worker request) is used. */
    TCCR0A = 0;
    TCCR0B = _BV(CS01);
    TIMSK0 = 0;
    worker_busy = 1; /* the items are fetched here directly */
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++) {
        chan *c = &chans[ch];
        uint8_t level = 0;
        c->next_ok = 0;
        c->state = ST_WAIT;
        refill(ch);
        advance(c);
        /* The edges at program tick 0 set the initial level before the timer runs. */
        for (uint8_t i = 0; i < 4 && c->tick == RD_AVR_START_LEAD; i++) {
            level = c->alevel;
            refill(ch);
            advance(c);
        }
        force_level(ch, level);
        refill(ch);
    }
    worker_busy = 0;
    TIFR1 = _BV(TOV1) | _BV(OCF1A) | _BV(OCF1B); /* no stale flags (simavr: see main.c) */
    TCCR1B = _BV(CS10); /* timer tick 0; program tick 0 is timer tick RD_AVR_START_LEAD */
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++)
        evaluate_any(ch);
}
