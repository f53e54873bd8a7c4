/* trace_writer.h - the LED edge trace both simulators write (protocol/SPEC.md §5).
 *
 * Rows stream to FILE.part while the simulation runs (a live reader may follow it) and the file
 * is renamed to FILE when the trace is closed: at the end of --duration, on SIGTERM/SIGINT or at a
 * simulated power cut. A simulator that is killed leaves FILE.part, never a half trace named FILE.
 *
 * t_ns = floor(tick * 10^9 / clock_hz + 1/2), computed in 64-bit integers without overflow for any
 * tick below 2^64 (the product is split into whole seconds and a remainder).
 */
#ifndef RD_HARNESS_TRACE_WRITER_H
#define RD_HARNESS_TRACE_WRITER_H

#include <stdint.h>
#include <stdio.h>

/* What the beacon transmits at program tick 0: the header key set of SPEC §5. */
typedef struct rh_trace_config {
    unsigned address;
    const char *coding, *header, *led_keys; /* names as rd_coding_name() & co. give them */
    unsigned beacon_id, id_bits;
    uint64_t symbol_period_q16;
    unsigned carrier_n, hf_half_period;
    unsigned fps_nominal_centi; /* written as fps_nominal=30.00 */
    unsigned program_error;
} rh_trace_config;

typedef struct rh_trace {
    FILE *f;
    char *path, *part;
    const char *prog; /* for messages */
    uint32_t clock_hz;
    int header_done, any_written, pending;
    uint64_t pending_tick;
    uint8_t pending_level[2], written_level[2];
} rh_trace;

/* floor(tick * 10^9 / clock_hz + 1/2) (SPEC §5). */
uint64_t rh_ns_of_ticks(uint64_t tick, uint32_t clock_hz);

/* Creates PATH.part for writing. 0, or -1 with a one-line message on stderr. */
int rh_trace_open(rh_trace *t, const char *prog, const char *path, uint32_t clock_hz);

/* Writes the header: source (simulator name), beacon (1-based position on the bus), clock_hz,
 * program_start_ns (simulated time of program tick 0; 0 when the clock starts there) and, unless
 * `c` is NULL (no application ever ran), the configuration keys. Once, before the first row. */
void rh_trace_header(rh_trace *t, const char *source, int beacon, uint64_t program_start_ns,
                     const rh_trace_config *c);

/* The levels after an edge at program tick `tick` (ticks never decrease). Rows at the same tick
 * merge (the last levels count); a row that changes neither level is dropped, except the first. */
void rh_trace_levels(rh_trace *t, uint64_t tick, uint8_t ring, uint8_t dot);

/* A run-summary line '# key=value' after the rows written so far (e.g. resets at the end). */
void rh_trace_summary(rh_trace *t, const char *key, uint64_t value);

/* Pushes the written rows to PATH.part (before a power-cut exit, for live readers). */
void rh_trace_flush(rh_trace *t);

/* Writes the pending row, closes and renames PATH.part to PATH. 0, or -1 with a message. Safe to
 * call on a trace that was never opened. */
int rh_trace_close(rh_trace *t);

#endif
