/* serial_number.h - the unique serial number of a simulated beacon, written into its EEPROM where
 * the flasher writes it on a real board (the last 8 bytes, SPEC.md §8.7), so the firmware reads it
 * as it would in the field. simavr does not model the signature row the AVR port falls back to.
 *
 * A serial is written only into a blank serial area (all 0xFF): an EEPROM file keeps its serial
 * for life, as a chip does. Without --serial it is derived from the EEPROM file's path and the
 * beacon's index on the bus, so beacons of one run and EEPROM files of one test differ.
 */
#ifndef RD_HARNESS_SERIAL_NUMBER_H
#define RD_HARNESS_SERIAL_NUMBER_H

#include <stddef.h>
#include <stdint.h>

#include "eeprom_file.h"

#define RH_SERIAL_BYTES 8u

/* The default serial of beacon `index` (0-based) whose EEPROM file is `path` (NULL: in memory). */
uint64_t rh_serial_default(const char *path, int index);

/* If image[offset .. offset + 8) is blank, store `serial` there (big endian) and in the file (NULL:
 * memory only). Returns 1 if it wrote, 0 if a serial was there already, -1 on a file error. */
int rh_serial_provision(rh_eeprom_file *file, uint8_t *image, size_t offset, uint64_t serial);

/* Parses 1..16 hex digits (optional 0x); 0 on error. */
int rh_serial_parse(const char *s, uint64_t *out);

#endif
