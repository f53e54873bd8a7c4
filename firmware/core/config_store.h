/* config_store.h - power-cut-safe storage of rd_config in EEPROM: two copies (A, B) with commit
 * byte, layout version, sequence number and CRC-16 (layout and reasoning: SPEC.md §8.6).
 *
 * A save rewrites the copy that is not the newest valid one: commit byte := 0x00 first, then the
 * other bytes, the commit byte := 0xA5 last. Whatever single byte write a power cut follows, the
 * next load finds the old configuration or the new one, never a mix and never the defaults
 * (tested exhaustively in firmware/tests/modbus_config_store_test.c).
 */
#ifndef RD_CONFIG_STORE_H
#define RD_CONFIG_STORE_H

#include <stdint.h>

#include "port.h"
#include "registers.h"

#define RD_STORE_COPY_A 0u     /* EEPROM offset of copy A */
#define RD_STORE_COPY_B 64u    /* EEPROM offset of copy B */
#define RD_STORE_COMMIT 0xA5u  /* commit byte of a complete copy */
#define RD_STORE_KEY_BYTES 16u /* the beacon key (SPEC.md §8.7), never readable over the bus */
/* payload: the config words, then key_set (1 byte) and the key; a copy without the key part
 * (RD_STORE_PAYLOAD_V1, written by firmware 0.1) loads as "no beacon key" */
#define RD_STORE_PAYLOAD_V1 (2u * RD_CONFIG_WORDS)
#define RD_STORE_PAYLOAD (RD_STORE_PAYLOAD_V1 + 1u + RD_STORE_KEY_BYTES)
#define RD_STORE_COPY_SIZE (5u + RD_STORE_PAYLOAD + 2u)
#define RD_STORE_EEPROM_MIN (RD_STORE_COPY_B + RD_STORE_COPY_SIZE) /* EEPROM bytes needed */

enum { RD_STORE_NONE = 0, RD_STORE_SLOT_A = 1, RD_STORE_SLOT_B = 2 };

/* The beacon key stored with the config (key_set 0: none, the factory key applies). */
typedef struct rd_store_key {
    uint8_t set;
    uint8_t key[RD_STORE_KEY_BYTES];
} rd_store_key;

typedef struct rd_store {
    const rd_port *port;
    uint16_t seq;     /* sequence number of the newest valid copy (0 if none) */
    uint8_t slot;     /* RD_STORE_SLOT_A/B: the newest valid copy; RD_STORE_NONE: none */
    uint8_t wrote;    /* the last save wrote to EEPROM (0: the content was already stored) */
    rd_store_key key; /* key of the newest copy */
} rd_store;

/* Read both copies and put the newest valid one into *out (factory defaults if none is valid).
 * Returns the slot it came from (RD_STORE_NONE for defaults). */
uint8_t rd_store_load(rd_store *s, const rd_port *port, rd_config *out);

/* Store *cfg (with the current key) as the new newest copy. Returns 0 on success, 1 if the port's
 * EEPROM is too small or the read-back differs (then the previous newest copy is still the one
 * that loads). When the newest copy already holds exactly this, nothing is written (wrote = 0). */
uint8_t rd_store_save(rd_store *s, const rd_config *cfg);

/* As rd_store_save(), with `key` replacing the stored key (s->key changes only on success). */
uint8_t rd_store_save_key(rd_store *s, const rd_config *cfg, const rd_store_key *key);

/* Check one copy at EEPROM offset `base`: 1 if valid (then *out, *seq and *key hold it; key may be
 * NULL), else 0 (then *out may hold anything: it is used as the work area). */
uint8_t rd_store_read_copy(const rd_port *port, uint16_t base, rd_config *out, uint16_t *seq,
                           rd_store_key *key);

/* The newest stored config into *out (factory defaults when none is stored). */
void rd_store_read_newest(const rd_store *s, rd_config *out);

/* 1 if the newest copy holds exactly *cfg with the current key (0 when none is stored). */
uint8_t rd_store_is_newest(const rd_store *s, const rd_config *cfg);

#endif
