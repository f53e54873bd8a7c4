/* siphash.h - SipHash-2-4 (Aumasson & Bernstein, 2012): a 64-bit MAC under a 128-bit key.
 *
 * Streaming, byte at a time, so callers never build the message in RAM (the MAC of a challenge
 * response is fed field by field from the request buffer). State: 41 bytes. Why SipHash and not
 * HMAC-SHA256 on the ATmega328P: SPEC.md §8.7.
 */
#ifndef RD_SIPHASH_H
#define RD_SIPHASH_H

#include <stdint.h>

typedef struct rd_sip {
    uint64_t v[4];
    uint64_t m;  /* message bytes of the current block, little endian */
    uint8_t len; /* message bytes so far (mod 256: SipHash uses the length mod 256) */
} rd_sip;

void rd_sip_init(rd_sip *s, const uint8_t key[16]);
/* the same with the key given as its two 8-byte halves */
void rd_sip_init2(rd_sip *s, const uint8_t k0[8], const uint8_t k1[8]);
void rd_sip_byte(rd_sip *s, uint8_t b);
void rd_sip_bytes(rd_sip *s, const uint8_t *p, uint8_t n);
uint64_t rd_sip_final(rd_sip *s);

#endif
