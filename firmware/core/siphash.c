/* siphash.c - SipHash-2-4, see siphash.h. */
#include "siphash.h"

static uint64_t rotl(uint64_t x, uint8_t b) {
    return (x << b) | (x >> (64u - b));
}

/* SipRound, written once and called in loops to keep the AVR code small */
static void sip_round(uint64_t *v) {
    v[0] += v[1];
    v[1] = rotl(v[1], 13) ^ v[0];
    v[0] = rotl(v[0], 32);
    v[2] += v[3];
    v[3] = rotl(v[3], 16) ^ v[2];
    v[0] += v[3];
    v[3] = rotl(v[3], 21) ^ v[0];
    v[2] += v[1];
    v[1] = rotl(v[1], 17) ^ v[2];
    v[2] = rotl(v[2], 32);
}

static void compress(rd_sip *s, uint64_t m, uint8_t rounds) {
    s->v[3] ^= m;
    while (rounds--)
        sip_round(s->v);
    s->v[0] ^= m;
}

static uint64_t le64(const uint8_t *p) {
    uint64_t x = 0;
    for (uint8_t i = 8; i--;)
        x = (x << 8) | p[i];
    return x;
}

void rd_sip_init(rd_sip *s, const uint8_t key[16]) {
    uint64_t k0 = le64(key), k1 = le64(key + 8);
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
