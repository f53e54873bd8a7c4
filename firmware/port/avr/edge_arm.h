/* edge_arm.h - Timer1 output-compare arming of the LED edges (ring = OC1A, dot = OC1B). */
#ifndef RD_AVR_EDGE_ARM_H
#define RD_AVR_EDGE_ARM_H

#include <stdint.h>

#include "port.h"

/* Program tick 0 (the core's tick 0) is this timer tick: the time it leaves for arming both
 * channels and enabling interrupts before the first edges are due. The simavr harness uses it to
 * date the trace from program tick 0. */
#define RD_AVR_START_LEAD 4096u

/* Largest HF half period made as a run by the compare interrupt alone (one counter window);
 * longer ones come edge by edge from the core. */
#define RD_AVR_MAX_RUN_HALF 49152u

/* One item of a channel's edge list: `edge`, then `run` HF toggles `half` ticks apart, each one
 * flipping the level (run = 0: a single edge). */
typedef struct rd_avr_item {
    rd_edge edge;
    uint16_t run;
    uint16_t half;
} rd_avr_item;

/* Provided by main.c: the next item of a channel (rd_app_next_edge + rd_app_take_hf_run), in timer
 * ticks. Called only from the edge worker (one caller at a time, interrupts enabled). */
rd_avr_item rd_avr_fetch_item(uint8_t ch);

/* Time base (Timer1 at clk/1, extended by its overflow interrupt); interrupts disabled. */
uint32_t rd_avr_ticks_locked(void);                  /* 32-bit tick count */
void rd_avr_now_parts(uint32_t *ovf, uint16_t *cnt); /* overflows and counter: 48-bit ticks */

/* Sets the initial levels (edges at tick 0) and starts Timer1 at clk/1; call with interrupts
 * disabled and the timer stopped at TCNT1 = 0. */
void rd_edge_start(void);

/* Edges that were already due when they could be armed and were made by a forced compare (late
 * by the interrupt latency). Zero in correct operation; the simulator tests read it. */
extern volatile uint16_t rd_avr_late_edges;

#endif
