/* program.h - a validated, precomputed transmission program built from an rd_config.
 *
 * A program is what the edge generator (edgegen.h) walks: the packet's symbols (2-bit indices into
 * a table of at most four symbol kinds), each kind's chip count and precomputed chip step, the
 * symbol and packet periods in split Q16 form, and per channel how the logical level maps onto the
 * LED (led_keys, SPEC §2). Building a program does the only divisions; the per-edge work is
 * additions and comparisons on 32-bit words (fast on the AVR).
 *
 * rd_program_check() is the validator the commissioning code calls on `apply` (0 = ok, else one of
 * the RD_PERR_* codes of encoder.h; the `last_error` register shows 256 + code).
 */
#ifndef RD_PROGRAM_H
#define RD_PROGRAM_H

#include <stdint.h>

#include "encoder.h"
#include "registers.h"

/* Shortest allowed symbol or chip floor(P / c), in timer ticks (16 us at 16 MHz; also the
 * `symbol_period` register minimum). A port that needs longer chips defines its own limit: on the
 * AVR every chip edge goes through the edge worker interrupt, and chips of 2000 ticks on both LEDs
 * starve the main loop (Modbus stops answering) while 3000 do not (measured in simavr), so the AVR
 * port builds with RD_MIN_CHIP_TICKS=4000 (real configurations have chips of 12000 ticks or more).
 */
#ifndef RD_MIN_CHIP_TICKS
#define RD_MIN_CHIP_TICKS 256u
#endif
/* Shortest allowed HF half period H, in timer ticks (10 us at 16 MHz: HF up to 50 kHz). A port
 * whose edge interrupts need longer defines its own limit: the AVR port follows both LEDs in HF
 * down to H = 350 (measured in simavr) and builds with RD_MIN_HF_TICKS=400. */
#ifndef RD_MIN_HF_TICKS
#define RD_MIN_HF_TICKS 160u
#endif
/* Longest allowed packet (M * P), in timer ticks: keeps every tick difference a positive int32. */
#define RD_MAX_PACKET_TICKS 0x7FFFFFFFul

/* How a symbol kind drives the logical level (SPEC §2). */
enum {
    RD_KIND_LEVEL = 0,   /* constant `first` for the whole symbol (1 chip) */
    RD_KIND_CARRIER = 1, /* `chips` chips starting with `first`, toggling at each chip boundary */
    RD_KIND_HF = 2       /* HF: starts at 1, toggles every hf_half ticks from the symbol start */
};

typedef struct rd_symkind {
    uint8_t type;    /* RD_KIND_* */
    uint8_t first;   /* logical level of chip 0 */
    uint16_t chips;  /* c: number of chips (1 for LEVEL and HF) */
    uint32_t q_tick; /* floor(P / c), whole ticks ... */
    uint16_t q_frac; /* ... and 2^-16 tick fraction */
    uint16_t r;      /* P mod c, in 2^-16 ticks: Bresenham step for floor(i P / c) */
} rd_symkind;

typedef struct rd_program {
    uint8_t coding;   /* RD_CODING_* this program transmits */
    uint8_t nsym;     /* M: symbols per packet */
    uint8_t nkinds;   /* entries used in kind[] */
    uint8_t keys;     /* effective led_keys */
    uint8_t mask[2];  /* per channel (RD_CH_RING, RD_CH_DOT): level = (logical & mask) ^ inv */
    uint8_t inv[2];   /* mask 0 means the channel is constant */
    uint16_t hf_half; /* H, ticks */
    uint32_t p_tick;  /* P = p_tick + p_frac / 65536 ticks */
    uint16_t p_frac;
    uint16_t pk_frac; /* packet length M * P, split like P */
    uint32_t pk_tick;
    rd_symkind kind[3]; /* at most three symbol kinds per coding (UPSOOK, UFSOOK: F, M, S) */
    uint8_t seq[(RD_MAX_SYMBOLS + 3) / 4]; /* kind index of symbol s in bits 2(s%4).. of seq[s/4] */
} rd_program;

/* Validates a configuration for transmission: 0 if it can be transmitted, else RD_PERR_*. */
int rd_program_check(const rd_config *cfg);

/* Builds the program for `cfg`. Returns 0, or the RD_PERR_* code (then *p is the `off` program). */
int rd_program_build(rd_program *p, const rd_config *cfg);

/* The identify pattern (SPEC §3.6): both LEDs on for 1/4 s, off for 1/4 s (2 Hz); one packet =
 * one blink period of 1/2 s. `tick_hz` is the timer tick rate. */
void rd_program_build_identify(rd_program *p, uint32_t tick_hz);

/* Kind index of symbol s. */
static inline uint8_t rd_program_kind_of(const rd_program *p, uint8_t s) {
    return (uint8_t)((p->seq[s >> 2] >> ((s & 3u) * 2u)) & 3u);
}

#endif
