/* siphash.c - SipHash-2-4, see siphash.h. */
#include "siphash.h"

/* The round is built from small out-of-line steps on the state in memory: avr-gcc otherwise keeps
 * several 64-bit temporaries in a 42-byte stack frame, and the MAC runs deep in the Modbus path. */
static __attribute__((noinline)) void add(uint64_t *a, const uint64_t *b) {
    *a += *b;
}

/* *x = rotl(*x, n) ^ *y */
static __attribute__((noinline)) void rotl_xor(uint64_t *x, uint8_t n, const uint64_t *y) {
    *x = ((*x << n) | (*x >> (64u - n))) ^ *y;
}

static __attribute__((noinline)) void rotl32(uint64_t *x) {
    *x = (*x << 32) | (*x >> 32);
}

/* SipRound */
static void sip_round(uint64_t *v) {
    add(&v[0], &v[1]);
    rotl_xor(&v[1], 13, &v[0]);
    rotl32(&v[0]);
    add(&v[2], &v[3]);
    rotl_xor(&v[3], 16, &v[2]);
    add(&v[0], &v[3]);
    rotl_xor(&v[3], 21, &v[0]);
    add(&v[2], &v[1]);
    rotl_xor(&v[1], 17, &v[2]);
    rotl32(&v[2]);
}

static void compress(rd_sip *s, uint64_t m, uint8_t rounds) {
    s->v[3] ^= m;
    while (rounds--)
        sip_round(s->v);
    s->v[0] ^= m;
}

static __attribute__((noinline)) uint64_t le64(const uint8_t *p) {
    uint64_t x = 0;
    for (uint8_t i = 8; i--;)
        x = (x << 8) | p[i];
    return x;
}

void rd_sip_init(rd_sip *s, const uint8_t key[16]) {
    rd_sip_init2(s, key, key + 8);
}

void rd_sip_init2(rd_sip *s, const uint8_t k0_bytes[8], const uint8_t k1_bytes[8]) {
    uint64_t k0 = le64(k0_bytes), k1 = le64(k1_bytes);
    s->v[0] = k0 ^ UINT64_C(0x736f6d6570736575);
    s->v[1] = k1 ^ UINT64_C(0x646f72616e646f6d);
    s->v[2] = k0 ^ UINT64_C(0x6c7967656e657261);
    s->v[3] = k1 ^ UINT64_C(0x7465646279746573);
    s->m = 0;
    s->len = 0;
}

void rd_sip_byte(rd_sip *s, uint8_t b) {
    uint8_t k = s->len & 7u;
    s->m |= (uint64_t)b << (8u * k);
    s->len++;
    if (k == 7u) {
        compress(s, s->m, 2);
        s->m = 0;
    }
}

void rd_sip_bytes(rd_sip *s, const uint8_t *p, uint8_t n) {
    while (n--)
        rd_sip_byte(s, *p++);
}

uint64_t rd_sip_final(rd_sip *s) {
    compress(s, s->m | ((uint64_t)s->len << 56), 2);
    s->v[2] ^= 0xFFu;
    for (uint8_t i = 0; i < 4; i++)
        sip_round(s->v);
    return s->v[0] ^ s->v[1] ^ s->v[2] ^ s->v[3];
}
