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

#define RD_STORE_COPY_A 0u    /* EEPROM offset of copy A */
#define RD_STORE_COPY_B 64u   /* EEPROM offset of copy B */
#define RD_STORE_COMMIT 0xA5u /* commit byte of a complete copy */
#define RD_STORE_PAYLOAD (2u * RD_CONFIG_WORDS)
#define RD_STORE_COPY_SIZE (5u + RD_STORE_PAYLOAD + 2u)
#define RD_STORE_EEPROM_MIN (RD_STORE_COPY_B + RD_STORE_COPY_SIZE) /* EEPROM bytes needed */

enum { RD_STORE_NONE = 0, RD_STORE_SLOT_A = 1, RD_STORE_SLOT_B = 2 };

typedef struct rd_store {
    const rd_port *port;
    uint16_t seq; /* sequence number of the newest valid copy (0 if none) */
    uint8_t slot; /* RD_STORE_SLOT_A/B: the newest valid copy; RD_STORE_NONE: none */
} rd_store;

/* Read both copies and put the newest valid one into *out (factory defaults if none is valid).
 * Returns the slot it came from (RD_STORE_NONE for defaults). */
uint8_t rd_store_load(rd_store *s, const rd_port *port, rd_config *out);

/* Store *cfg as the new newest copy. Returns 0 on success, 1 if the port's EEPROM is too small or
 * the read-back differs (then the previous newest copy is still the one that loads). */
uint8_t rd_store_save(rd_store *s, const rd_config *cfg);

/* Check one copy at EEPROM offset `base`: 1 if valid (then *out and *seq hold it), else 0 (then
 * *out may hold anything: it is used as the work area). */
uint8_t rd_store_read_copy(const rd_port *port, uint16_t base, rd_config *out, uint16_t *seq);

#endif
