/* core_vectors.c - every protocol/vectors/NAME.vec file through the C encoder and edge generator:
 * the symbol string and every edge row (tick, ring, dot) and the end tick must be identical.
 * Usage: core_vectors DIR   (exit 0 when all files pass; a directory without vectors fails). */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdio.h>
#include <string.h>

#include "core_edges.h"
#include "core_test.h"
#include "encoder.h"
#include "program.h"

static int lookup(const char *const *names, int n, const char *s) {
    for (int i = 0; i < n; i++)
        if (strcmp(names[i], s) == 0)
            return i;
    return -1;
}

static const char *const CODINGS[] = {"off",    "steady", "rupsook", "tupsook",
                                      "upsook", "ufsook", "lookup",  "spb"};
static const char *const HEADERS[] = {"long", "short"};
static const char *const KEYS[] = {"both", "ring", "ring_dot"};

/* Checks one vector file; returns the number of problems found. */
static int check_file(const char *path) {
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "%s: cannot open\n", path);
        return 1;
    }
    rd_config cfg;
    rd_config_defaults(&cfg);
    unsigned long long packets = 0, end = 0, clock_hz = 0;
    int have_end = 0, in_edges = 0, bad = 0;
    char *symbols = NULL;
    rd_rows want = {0};
    char line[4096];
    unsigned lineno = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        line[strcspn(line, "\r\n")] = '\0';
        if (line[0] == '#' || line[0] == '\0')
            continue;
        if (in_edges) {
            unsigned long long t;
            unsigned r, d;
            if (sscanf(line, "end %llu", &end) == 1) {
                have_end = 1;
                in_edges = 0;
            } else if (sscanf(line, "%llu %u %u", &t, &r, &d) == 3) {
                rows_push(&want, t, (uint8_t)r, (uint8_t)d);
            } else {
                fprintf(stderr, "%s:%u: expected 'tick ring dot' or 'end TICK'\n", path, lineno);
                bad++;
                break;
            }
            continue;
        }
        char key[64];
        int off = 0;
        if (sscanf(line, "%63s %n", key, &off) < 1)
            continue;
        const char *val = line + off;
        unsigned long long v = strtoull(val, NULL, 10);
        if (!strcmp(key, "coding")) {
            int c = lookup(CODINGS, 8, val);
            if (c < 0) {
                fprintf(stderr, "%s:%u: unknown coding '%s'\n", path, lineno, val);
                bad++;
            }
            cfg.coding = (uint8_t)c;
        } else if (!strcmp(key, "id"))
            cfg.beacon_id = (uint16_t)v;
        else if (!strcmp(key, "bits"))
            cfg.id_bits = (uint8_t)v;
        else if (!strcmp(key, "header"))
            cfg.header = (uint8_t)lookup(HEADERS, 2, val);
        else if (!strcmp(key, "led_keys"))
            cfg.led_keys = (uint8_t)lookup(KEYS, 3, val);
        else if (!strcmp(key, "carrier_n"))
            cfg.carrier_n = (uint8_t)v;
        else if (!strcmp(key, "hf_half_period"))
            cfg.hf_half_period = (uint16_t)v;
        else if (!strcmp(key, "symbol_period_q16"))
            cfg.symbol_period = v;
        else if (!strcmp(key, "clock_hz"))
            clock_hz = v;
        else if (!strcmp(key, "packets"))
            packets = v;
        else if (!strcmp(key, "symbols"))
            symbols = strdup(val);
        else if (!strcmp(key, "edges"))
            in_edges = 1;
        /* other keys (fps, comments of the generator, ...) are informative */
    }
    fclose(f);
    if (!symbols || !have_end || packets == 0) {
        fprintf(stderr, "%s: missing symbols, packets or end line\n", path);
        free(symbols);
        free(want.v);
        return bad + 1;
    }
    (void)clock_hz;
    char got[RD_MAX_SYMBOLS + 1];
    int n = rd_encode(&cfg, got);
    if (n < 0 || strcmp(got, symbols) != 0) {
        fprintf(stderr, "%s: symbols differ: C '%s' (%d), vector '%s'\n", path, got, n, symbols);
        bad++;
    }
    rd_program p;
    int err = rd_program_build(&p, &cfg);
    if (err) {
        fprintf(stderr, "%s: rd_program_check rejects the vector's config (error %d)\n", path, err);
        bad++;
    } else {
        rd_rows have = {0};
        uint64_t got_end = generate_rows(&p, packets, &have);
        if (got_end != end) {
            fprintf(stderr, "%s: end tick C %llu, vector %llu\n", path, (unsigned long long)got_end,
                    end);
            bad++;
        }
        size_t m = have.n < want.n ? have.n : want.n;
        for (size_t i = 0; i < m; i++) {
            if (have.v[i].tick != want.v[i].tick || have.v[i].ring != want.v[i].ring ||
                have.v[i].dot != want.v[i].dot) {
                fprintf(stderr, "%s: edge row %zu: C %llu %u %u, vector %llu %u %u\n", path, i,
                        (unsigned long long)have.v[i].tick, have.v[i].ring, have.v[i].dot,
                        (unsigned long long)want.v[i].tick, want.v[i].ring, want.v[i].dot);
                bad++;
                break;
            }
        }
        if (have.n != want.n) {
            fprintf(stderr, "%s: %zu edge rows in C, %zu in the vector\n", path, have.n, want.n);
            bad++;
        }
        free(have.v);
    }
    free(symbols);
    free(want.v);
    return bad;
}

static int by_name(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s VECTOR_DIR\n", argv[0]);
        return 2;
    }
    DIR *dir = opendir(argv[1]);
    if (!dir) {
        fprintf(stderr, "%s: cannot open vector directory\n", argv[1]);
        return 1;
    }
    char **names = NULL;
    size_t n = 0;
    struct dirent *de;
    while ((de = readdir(dir))) {
        size_t len = strlen(de->d_name);
        if (len > 4 && strcmp(de->d_name + len - 4, ".vec") == 0) {
            names = (char **)realloc(names, (n + 1) * sizeof *names);
            names[n++] = strdup(de->d_name);
        }
    }
    closedir(dir);
    if (n == 0) {
        fprintf(stderr, "%s: no .vec files\n", argv[1]);
        return 1;
    }
    qsort(names, n, sizeof *names, by_name);
    size_t failed = 0;
    for (size_t i = 0; i < n; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", argv[1], names[i]);
        if (check_file(path))
            failed++;
        free(names[i]);
    }
    free(names);
    if (rd_nonincreasing_edges) {
        fprintf(stderr, "core_vectors: %llu edges not after the previous edge of their channel\n",
                (unsigned long long)rd_nonincreasing_edges);
        failed++;
    }
    if (failed) {
        fprintf(stderr, "core_vectors: %zu of %zu vector files failed\n", failed, n);
        return 1;
    }
    printf("core_vectors: ok (%zu vector files)\n", n);
    return 0;
}
