/* avrsim_pins.c - the LED outputs as the ATmega328P makes them, and the edge trace.
 *
 * While a channel's compare output mode (COM1x in TCCR1A) is non-zero the pin shows the
 * output-compare latch, otherwise the PORTB bit. simavr reports compare matches when its cycle
 * timer runs, which can be a few cycles after the match when a multi-cycle instruction is
 * executing; each compare-made edge is therefore dated from the compare register and the instant
 * Timer1 was started (the counter is free-running at clk/1 and never written), which is exactly
 * the match cycle. Trace ticks are CPU cycles since program tick 0 of the first boot (Timer1 start
 * + RD_AVR_START_LEAD), minus one for compare edges: the counter value at the match, as the
 * firmware computes it.
 *
 * Because compare edges are dated back by up to MATCH_SLACK cycles, edges wait in a short sorted
 * queue and go to the trace once they are older than STREAM_HORIZON cycles.
 */
#include <stdlib.h>
#include <string.h>

#include "avr_ioport.h"
#include "avr_timer.h"
#include "sim_irq.h"

#include "avrsim.h"
#include "edge_arm.h" /* RD_AVR_START_LEAD */

/* simavr 1.6 also raises the compare output at every overflow and on every OCR write, with the
 * inverse of the compare action (a PWM rule it applies in normal mode too, where the ATmega328P
 * leaves the pin alone). A compare is a raise carrying the compare action within a few cycles
 * after a true match of the current OCR1x value. */
#define MATCH_SLACK 64u
/* simavr 1.6 re-arms the compares of a new counter period in its overflow callback and skips a
 * compare whose match lies in the cycles by which that callback ran late (it runs after the
 * instruction in progress): an OCR1x of 0..3 can be missed for a whole period. A watcher a few
 * cycles after every overflow makes such a missed compare as the hardware would: latch, edge
 * (dated exactly) and interrupt flag. */
#define OVF_WATCH_DELAY 12u
/* No edge is ever dated further back than this (MATCH_SLACK + 1, OVF_WATCH_DELAY). */
#define STREAM_HORIZON 1024u

static const uint8_t pin_bit[2] = {RD_PIN_RING_BIT, RD_PIN_DOT_BIT};
static const uint8_t com_shift[2] = {6, 4};
static uint8_t latch[2], shown[2];
static int timer_running, program_started;
static uint64_t timer_start_cycle, program_start_cycle;
static uint64_t last_match[2];
static uint64_t dbg_last_match[2]; /* for AVRSIM_DEBUG_OCR */
static avr_int_vector_t *compare_vector[2];
unsigned long pins_missed_compares;
unsigned timer_starts;

/* ------------------------------------------------------------------ edge queue */

typedef struct edge_event {
    uint64_t cycle; /* CPU cycle since power-on */
    uint8_t ch, level;
} edge_event;

static edge_event *queue;
static size_t queued, queue_cap;
static uint8_t traced_level[2]; /* levels after the last edge given to the trace */

/* Inserts in cycle order; equal cycles keep their arrival order (per-channel order). */
static void push_event(uint64_t cycle, uint8_t ch, uint8_t level) {
    if (queued == queue_cap) {
        queue_cap = queue_cap ? 2 * queue_cap : 1024;
        queue = realloc(queue, queue_cap * sizeof *queue);
        if (!queue) {
            fprintf(stderr, "%s: out of memory\n", PROG);
            exit(1);
        }
    }
    size_t j = queued++;
    while (j > 0 && queue[j - 1].cycle > cycle) {
        queue[j] = queue[j - 1];
        j--;
    }
    queue[j] = (edge_event){cycle, ch, level};
}

/* Gives every queued edge before cycle `until` to the trace. */
static void drain(uint64_t until) {
    size_t i = 0;
    for (; i < queued && queue[i].cycle < until; i++) {
        const edge_event *e = &queue[i];
        traced_level[e->ch] = e->level;
        uint64_t tick = e->cycle > program_start_cycle ? e->cycle - program_start_cycle : 0;
        rh_trace_levels(&trace, tick, traced_level[0], traced_level[1]);
    }
    memmove(queue, queue + i, (queued - i) * sizeof *queue);
    queued -= i;
}

void pins_stream(uint64_t cycle) {
    static uint64_t flushed_at;
    if (program_started && cycle > STREAM_HORIZON)
        drain(cycle - STREAM_HORIZON);
    if (cycle - flushed_at >= CLOCK_HZ / 10) { /* live readers of FILE.part: 0.1 s behind at most */
        rh_trace_flush(&trace);
        flushed_at = cycle;
    }
}

void pins_finish(void) {
    if (!program_started) { /* the application never started: both LEDs stayed off */
        rh_trace_header(&trace, PROG, 1, 0, hooks_config());
        rh_trace_levels(&trace, 0, 0, 0);
    } else {
        drain(UINT64_MAX);
    }
    uint64_t end =
        program_started && avr->cycle > program_start_cycle ? avr->cycle - program_start_cycle : 0;
    rh_trace_summary(&trace, "end_ns", rh_ns_of_ticks(end, CLOCK_HZ));
    rh_trace_summary(&trace, "resets", hooks_resets);
    rh_trace_summary(&trace, "timer_starts", timer_starts);
    rh_trace_summary(&trace, "notes", hooks_notes);
    rh_trace_summary(&trace, "simavr_missed_compares", pins_missed_compares);
    free(queue);
    queue = NULL;
    queued = queue_cap = 0;
}

/* ------------------------------------------------------------------ pin model */

static uint8_t com_mode(uint8_t ch) {
    return (avr->data[A_TCCR1A] >> com_shift[ch]) & 3u;
}

static uint8_t output_level(uint8_t ch) {
    if (com_mode(ch))
        return latch[ch];
    uint8_t m = (uint8_t)(1u << pin_bit[ch]);
    return (avr->data[A_DDRB] & m) && (avr->data[A_PORTB] & m) ? 1 : 0;
}

void pins_update(uint8_t ch, uint64_t cycle) {
    uint8_t lv = output_level(ch);
    if (lv == shown[ch])
        return;
    shown[ch] = lv;
    if (program_started)
        push_event(cycle, ch, lv);
}

/* OCR1x as the compare unit holds it. The firmware writes the high byte first: on the chip it waits
 * in TEMP until the low byte is written, but simavr 1.6 stores it in the register at once, so
 * between the two writes the data space shows a torn value (new high, old low byte). simavr's own
 * compare takes the value at the low-byte write (avrsim_hooks.c calls pins_ocr_written); the
 * overflow watcher and the match dating must not read the torn bytes either (a watcher running
 * between the two writes once saw OCR1B = 0x000A between 0xFF0A and 0x009C and made a compare
 * that never happened). */
static uint16_t ocr_value[2];

void pins_ocr_written(uint8_t ch) {
    ocr_value[ch] = ch == 0 ? (uint16_t)(avr->data[A_OCR1AL] | avr->data[A_OCR1AH] << 8)
                            : (uint16_t)(avr->data[A_OCR1BL] | avr->data[A_OCR1BH] << 8);
}

static uint16_t ocr(uint8_t ch) {
    return ocr_value[ch];
}

/* Cycles since the compare match of channel `ch` that simavr reports now (see the file comment):
 * the match happened when the counter passed OCR1x, i.e. (cycle - start) = OCR1x + 1 mod 2^16. */
static uint16_t match_phase(uint8_t ch) {
    uint64_t elapsed = avr->cycle - timer_start_cycle;
    return (uint16_t)((elapsed - ((uint32_t)ocr(ch) + 1u)) & 0xFFFFu);
}

static void on_compare(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    uint8_t ch = (uint8_t)(uintptr_t)param;
    if (!timer_running)
        return;
    uint16_t phase = match_phase(ch);
    uint64_t match = avr->cycle - phase;
    if (debug_ocr)
        fprintf(stderr, "comp ch=%u v=%u el=%llu phase=%u\n", ch, value,
                (unsigned long long)(avr->cycle - timer_start_cycle), phase);
    /* The spurious raises carry the inverse of the compare action (set-on-match raises 0), and
     * one can fall on the very cycle of a true match; a true compare carries the action. */
    uint8_t mode = com_mode(ch);
    int action_ok = (mode == 3 && (value & 1u)) || (mode == 2 && !(value & 1u)) || mode == 1;
    if (phase > MATCH_SLACK || !action_ok || (mode == 1 && match == last_match[ch]))
        return;
    last_match[ch] = match;
    latch[ch] = value & 1u;
    dbg_last_match[ch] = match;
    pins_update(ch, match - 1u); /* minus one: the counter value at the match */
}

static avr_cycle_count_t overflow_watch(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)param;
    if (!timer_running)
        return 0;
    uint64_t period_start = when - OVF_WATCH_DELAY; /* the counter read 0 at this cycle */
    for (uint8_t ch = 0; ch < 2; ch++) {
        uint16_t o = ocr(ch);
        uint64_t match = period_start + o + 1u;
        if (o >= OVF_WATCH_DELAY - 1u || match == last_match[ch])
            continue;
        uint8_t mode = com_mode(ch);
        last_match[ch] = match;
        pins_missed_compares++;
        if (mode == 2)
            latch[ch] = 0;
        else if (mode == 3)
            latch[ch] = 1;
        else if (mode == 1)
            latch[ch] ^= 1u;
        pins_update(ch, match - 1u);
        if (compare_vector[ch])
            avr_raise_interrupt(a, compare_vector[ch]);
    }
    return when + 65536u;
}

static avr_int_vector_t *find_vector(uint8_t number) {
    for (int i = 0; i < avr->interrupts.vector_count; i++)
        if (avr->interrupts.vector[i] && avr->interrupts.vector[i]->vector == number)
            return avr->interrupts.vector[i];
    return NULL;
}

void pins_timer_control(int running, uint64_t cycle) {
    if (!running) {
        timer_running = 0;
        return;
    }
    timer_running = 1;
    timer_start_cycle = cycle;
    timer_starts++;
    avr_cycle_timer_cancel(avr, overflow_watch, NULL);
    avr_cycle_timer_register(avr, 65536u + OVF_WATCH_DELAY, overflow_watch, NULL);
    if (!program_started) {
        program_started = 1;
        program_start_cycle = cycle + RD_AVR_START_LEAD; /* program tick 0 */
        rh_trace_header(&trace, PROG, 1, avrsim_ns(program_start_cycle), hooks_config());
        for (uint8_t ch = 0; ch < 2; ch++) /* levels at program tick 0 (queued before the lead) */
            push_event(cycle, ch, shown[ch]);
    }
}

void pins_force_compare(uint8_t foc_bits, uint64_t cycle) {
    if (debug_ocr)
        fprintf(stderr, "foc v=%02x el=%llu\n", foc_bits,
                (unsigned long long)(cycle - timer_start_cycle));
    for (uint8_t ch = 0; ch < 2; ch++) {
        if (!(foc_bits & (0x80u >> ch)))
            continue;
        switch (com_mode(ch)) {
        case 1:
            latch[ch] ^= 1u;
            break;
        case 2:
            latch[ch] = 0;
            break;
        case 3:
            latch[ch] = 1;
            break;
        default:
            break;
        }
        pins_update(ch, cycle);
    }
}

void pins_reset(uint64_t cycle) {
    timer_running = 0;
    latch[0] = latch[1] = 0;
    ocr_value[0] = ocr_value[1] = 0; /* OCR1A/OCR1B read 0 after any reset */
    /* all pins are inputs now: the gate pull-downs switch the LEDs off */
    pins_update(0, cycle);
    pins_update(1, cycle);
}

static void on_portb(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)value, (void)param;
    pins_update(0, avr->cycle);
    pins_update(1, avr->cycle);
}

uint64_t pins_last_match(uint8_t ch) {
    return dbg_last_match[ch];
}

void pins_attach(void) {
    avr_irq_t *t1 = avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('1'), TIMER_IRQ_OUT_COMP);
    avr_irq_register_notify(t1, on_compare, (void *)(uintptr_t)0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('1'), TIMER_IRQ_OUT_COMP + 1),
                            on_compare, (void *)(uintptr_t)1);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), IOPORT_IRQ_REG_PORT),
                            on_portb, NULL);
    compare_vector[0] = find_vector(11); /* TIMER1_COMPA */
    compare_vector[1] = find_vector(12); /* TIMER1_COMPB */
}
