/* eeprom_file.h - a simulated beacon's EEPROM kept in a file (--eeprom FILE).
 *
 * The file holds the whole EEPROM image. A missing or empty file is an erased EEPROM (0xFF) and is
 * created at once, so an unwritable path fails before the simulation starts. Writes go to the file
 * byte by byte as the EEPROM takes them, so a killed simulator or a simulated power cut leaves
 * exactly the bytes written so far.
 */
#ifndef RD_HARNESS_EEPROM_FILE_H
#define RD_HARNESS_EEPROM_FILE_H

#include <stddef.h>
#include <stdint.h>

typedef struct rh_eeprom_file {
    int fd; /* -1: no file (EEPROM in memory only) */
    const char *prog;
    char path[4096];
} rh_eeprom_file;

/* Opens PATH (NULL: memory only) and fills image[0..size) from it. 0, or -1 with a one-line
 * message on stderr (cannot create it, or it holds a number of bytes other than 0 or `size`). */
int rh_eeprom_file_open(rh_eeprom_file *e, const char *prog, const char *path, uint8_t *image,
                        size_t size);

/* Stores bytes [addr, addr + n) of the image. 0, or -1 with a message. */
int rh_eeprom_file_write(rh_eeprom_file *e, size_t addr, const uint8_t *bytes, size_t n);

/* Stores every byte where `image` differs from `stored`, then copies it to `stored`. */
int rh_eeprom_file_sync(rh_eeprom_file *e, const uint8_t *image, uint8_t *stored, size_t size);

void rh_eeprom_file_close(rh_eeprom_file *e);

#endif
