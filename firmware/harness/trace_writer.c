/* trace_writer.c - see trace_writer.h. */
#define _POSIX_C_SOURCE 200809L
#include "trace_writer.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

uint64_t rh_ns_of_ticks(uint64_t tick, uint32_t clock_hz) {
    uint64_t q = tick / clock_hz, r = tick % clock_hz; /* r < 2^32: 2 r 10^9 < 2^63 */
    return q * 1000000000ull + (2u * r * 1000000000ull + clock_hz) / (2u * (uint64_t)clock_hz);
}

int rh_trace_open(rh_trace *t, const char *prog, const char *path, uint32_t clock_hz) {
    memset(t, 0, sizeof *t);
    t->prog = prog;
    t->clock_hz = clock_hz;
    size_t n = strlen(path);
    t->path = strdup(path);
    t->part = (char *)malloc(n + sizeof ".part");
    if (!t->path || !t->part) {
        fprintf(stderr, "%s: out of memory\n", prog);
        return -1;
    }
    memcpy(t->part, path, n);
    memcpy(t->part + n, ".part", sizeof ".part");
    t->f = fopen(t->part, "w");
    if (!t->f) {
        fprintf(stderr, "%s: %s: cannot write trace: %s\n", prog, t->part, strerror(errno));
        return -1;
    }
    return 0;
}

void rh_trace_header(rh_trace *t, const char *source, int beacon, uint64_t program_start_ns,
                     const rh_trace_config *c) {
    if (!t->f || t->header_done)
        return;
    t->header_done = 1;
    fprintf(t->f, "# ringdot edge trace source=%s beacon=%d\n", source, beacon);
    fprintf(t->f, "# clock_hz=%lu program_start_ns=%llu\n", (unsigned long)t->clock_hz,
            (unsigned long long)program_start_ns);
    if (!c)
        return;
    fprintf(t->f, "# address=%u coding=%s id=%u bits=%u header=%s led_keys=%s\n", c->address,
            c->coding, c->beacon_id, c->id_bits, c->header, c->led_keys);
    fprintf(t->f,
            "# symbol_period_q16=%llu carrier_n=%u hf_half_period=%u fps_nominal=%u.%02u "
            "program_error=%u\n",
            (unsigned long long)c->symbol_period_q16, c->carrier_n, c->hf_half_period,
            c->fps_nominal_centi / 100u, c->fps_nominal_centi % 100u, c->program_error);
}

static void write_pending(rh_trace *t) {
    if (!t->pending)
        return;
    t->pending = 0;
    if (t->any_written && t->pending_level[0] == t->written_level[0] &&
        t->pending_level[1] == t->written_level[1])
        return;
    fprintf(t->f, "%llu %u %u\n", (unsigned long long)rh_ns_of_ticks(t->pending_tick, t->clock_hz),
            t->pending_level[0], t->pending_level[1]);
    t->written_level[0] = t->pending_level[0];
    t->written_level[1] = t->pending_level[1];
    t->any_written = 1;
}

void rh_trace_levels(rh_trace *t, uint64_t tick, uint8_t ring, uint8_t dot) {
    if (!t->f)
        return;
    if (t->pending && tick != t->pending_tick)
        write_pending(t);
    t->pending = 1;
    t->pending_tick = tick;
    t->pending_level[0] = ring ? 1u : 0u;
    t->pending_level[1] = dot ? 1u : 0u;
}

void rh_trace_summary(rh_trace *t, const char *key, uint64_t value) {
    if (!t->f)
        return;
    write_pending(t);
    fprintf(t->f, "# %s=%llu\n", key, (unsigned long long)value);
}

void rh_trace_flush(rh_trace *t) {
    if (t->f)
        fflush(t->f);
}

int rh_trace_close(rh_trace *t) {
    int rc = 0;
    if (t->f) {
        write_pending(t);
        int bad = fclose(t->f) != 0;
        t->f = NULL;
        if (bad || rename(t->part, t->path) != 0) {
            fprintf(stderr, "%s: %s: cannot finish trace: %s\n", t->prog, t->path, strerror(errno));
            rc = -1;
        }
    }
    free(t->path);
    free(t->part);
    t->path = t->part = NULL;
    return rc;
}
