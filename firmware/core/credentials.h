/* credentials.h - who may unlock a beacon: its serial number, its key, challenge nonces and the
 * lockout after wrong answers (SPEC.md §8.7).
 *
 * The beacon key (16 bytes, kept with the config, never readable) is derived by the host from the
 * site key and this beacon's serial; until one is set, the public factory key applies. A
 * request that needs the key carries tag = SipHash-2-4(key, op || serial || nonce || arguments);
 * the nonce is (epoch, count): epoch is a persisted counter, committed once per boot by the first
 * check, count advances after every check, so no nonce is ever checked twice. Wrong
 * answers are counted in EEPROM; from the third on each one blocks checks for 2^(n-3) s (at most
 * an hour), also after a reset.
 */
#ifndef RD_CREDENTIALS_H
#define RD_CREDENTIALS_H

#include <stdint.h>

#include "config_store.h"
#include "nv_counter.h"
#include "port.h"

#define RD_CRED_SERIAL_BYTES 8u
#define RD_CRED_NONCE_BYTES 8u
#define RD_CRED_TAG_BYTES 8u
/* EEPROM areas: three counters after the config copies; the serial in the last 8 bytes of a
 * 1 KiB EEPROM, where the flasher writes it */
#define RD_CRED_NV_EPOCH 128u
#define RD_CRED_NV_FAILURES (RD_CRED_NV_EPOCH + RD_NV_SIZE)
#define RD_CRED_NV_WEAR (RD_CRED_NV_FAILURES + RD_NV_SIZE)
#define RD_CRED_SERIAL_EEPROM 1016u
#define RD_CRED_FREE_FAILURES 3u /* wrong answers without back-off */
#define RD_CRED_MAX_BACKOFF_S 3600u

/* The factory key is public: the serial twice (serial || serial). It costs no RAM (constants live
 * in RAM on the AVR) and proves nothing, which is all a factory key can do. */
void rd_cred_factory_key(const uint8_t serial[RD_CRED_SERIAL_BYTES], uint8_t key[16]);

enum { RD_CRED_OK = 0, RD_CRED_WRONG = 1, RD_CRED_LOCKED_OUT = 2 };

typedef struct rd_cred {
    const rd_port *port;
    const rd_store *store; /* the beacon key */
    uint8_t serial[RD_CRED_SERIAL_BYTES];
    uint32_t epoch; /* 0: not drawn yet this boot */
    uint32_t count;
    uint32_t now_s;
    uint32_t lockout_until_s;
    uint16_t attempts; /* since boot */
    rd_nv nv_epoch, nv_failures;
} rd_cred;

void rd_cred_init(rd_cred *c, const rd_port *port, const rd_store *store);

/* Advance the clock (seconds since boot). */
void rd_cred_tick(rd_cred *c, uint32_t now_s);

/* The current nonce (writes nothing; the first check of a boot commits its epoch). */
void rd_cred_nonce(rd_cred *c, uint8_t out[RD_CRED_NONCE_BYTES]);

/* 1 while wrong answers block checks */
uint8_t rd_cred_locked_out(const rd_cred *c);
uint16_t rd_cred_lockout_remaining(const rd_cred *c);
uint16_t rd_cred_failures(const rd_cred *c);

/* Check tag = MAC(op || serial || nonce || args[0..n-1]) against the beacon key; counts the
 * attempt, consumes the nonce, updates the lockout. Returns RD_CRED_*. */
uint8_t rd_cred_check(rd_cred *c, uint8_t op, const uint8_t *args, uint8_t n, const uint8_t *tag);

/* Check the factory unlock value (the `unlock` register): right only while no beacon key is set.
 * Counted and locked out like rd_cred_check(). */
uint8_t rd_cred_check_factory(rd_cred *c, uint16_t value);

/* XOR key stream block `i` into buf[0..7] (a key sent encrypted under the current key and nonce):
 * the MAC of 'K' || serial || nonce || i. Call before rd_cred_check() consumes the nonce. */
void rd_cred_keystream_xor(rd_cred *c, uint8_t i, uint8_t *buf);

#endif
