/* edge_arm.h - Timer1 output-compare arming of the LED edges (ring = OC1A, dot = OC1B). */
#ifndef RD_AVR_EDGE_ARM_H
#define RD_AVR_EDGE_ARM_H

#include <stdint.h>

#include "port.h"

/* Provided by main.c: the next edge of a channel (from the core) and the 32-bit tick count
 * (interrupts disabled). */
rd_edge rd_avr_fetch_edge(uint8_t ch);
uint32_t rd_avr_ticks_locked(void);

/* Sets the initial levels (edges at tick 0) and starts Timer1 at clk/1; call with interrupts
 * disabled and the timer stopped at TCNT1 = 0. */
void rd_edge_start(void);

/* Body of the compare-match interrupt of channel `ch`, `now` = rd_avr_ticks_locked(). */
void rd_edge_compare_isr(uint8_t ch, uint32_t now);

/* Edges that were already due when they could be armed and were made by a forced compare (late
 * by the interrupt latency). Zero in correct operation; the simulator tests read it. */
extern volatile uint16_t rd_avr_late_edges;

#endif
