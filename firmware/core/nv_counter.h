/* nv_counter.h - a 32-bit value in EEPROM that survives a power cut during its update.
 *
 * Two 8-byte copies {sequence (2), value (4), CRC-16 (2)}; a write goes to the copy that does not
 * hold the newest valid value, so a torn write leaves the previous value readable. Used for the
 * nonce epoch, the failed-unlock count and the EEPROM wear counter (SPEC.md §8.6, §8.7).
 */
#ifndef RD_NV_COUNTER_H
#define RD_NV_COUNTER_H

#include <stdint.h>

#include "port.h"

#define RD_NV_COPY_SIZE 8u
#define RD_NV_SIZE (2u * RD_NV_COPY_SIZE) /* EEPROM bytes of one counter */

typedef struct rd_nv {
    uint16_t base;  /* EEPROM offset of copy 0 */
    uint16_t seq;   /* sequence of the newest valid copy */
    uint8_t newest; /* 0 or 1: copy holding `value`; 2: none valid */
    uint32_t value;
} rd_nv;

/* Reads both copies; value 0 when neither is valid or the EEPROM is too small. */
void rd_nv_load(rd_nv *n, const rd_port *port, uint16_t base);

/* Stores `value` (nothing is written when it is already the stored value). */
void rd_nv_store(rd_nv *n, const rd_port *port, uint32_t value);

#endif
