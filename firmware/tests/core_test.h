/* core_test.h - minimal checking helpers for the firmware core unit tests (host build). */
#ifndef RD_CORE_TEST_H
#define RD_CORE_TEST_H

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>

static int rd_test_failures __attribute__((unused));

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);               \
            rd_test_failures++;                                                                    \
        }                                                                                          \
    } while (0)

#define CHECK_EQ_U64(a, b)                                                                         \
    do {                                                                                           \
        uint64_t a_ = (uint64_t)(a), b_ = (uint64_t)(b);                                           \
        if (a_ != b_) {                                                                            \
            fprintf(stderr, "%s:%d: %s == %" PRIu64 ", expected %s == %" PRIu64 "\n", __FILE__,    \
                    __LINE__, #a, a_, #b, b_);                                                     \
            rd_test_failures++;                                                                    \
        }                                                                                          \
    } while (0)

/* Ends main(): prints a one-line summary, exit status 1 on any failure. */
#define TEST_DONE(name)                                                                            \
    do {                                                                                           \
        if (rd_test_failures) {                                                                    \
            fprintf(stderr, "%s: %d check(s) failed\n", name, rd_test_failures);                   \
            return 1;                                                                              \
        }                                                                                          \
        printf("%s: ok\n", name);                                                                  \
        return 0;                                                                                  \
    } while (0)

/* Deterministic pseudo-random numbers (xorshift64*), so failures reproduce. */
static uint64_t rd_test_rng = 0x9E3779B97F4A7C15ull;
static inline uint64_t rd_rand(void) {
    rd_test_rng ^= rd_test_rng >> 12;
    rd_test_rng ^= rd_test_rng << 25;
    rd_test_rng ^= rd_test_rng >> 27;
    return rd_test_rng * 0x2545F4914F6CDD1Dull;
}
static inline uint64_t rd_rand_range(uint64_t lo, uint64_t hi) { /* inclusive */
    return lo + rd_rand() % (hi - lo + 1);
}

#endif
