/* avrsim_eeprom.c - the simulated EEPROM in its file (--eeprom, harness/eeprom_file.h). Loaded
 * before the MCU runs; after every slice with an EEPROM write the bytes that changed are stored. */
#include <stdlib.h>

#include "avr_eeprom.h"

#include "avrsim.h"
#include "eeprom_file.h"
#include "serial_number.h"

static rh_eeprom_file file = {.fd = -1};
static uint8_t stored[EEPROM_BYTES]; /* what the file holds */

/* The EEPROM file (or, without one, an erased EEPROM), with a serial number where the flasher
 * writes it if it has none (harness/serial_number.h). */
void eeprom_load(void) {
    if (rh_eeprom_file_open(&file, PROG, opt.common.eeprom, stored, sizeof stored) != 0)
        exit(RH_EXIT_USAGE);
    uint64_t serial = opt.have_serial ? opt.serial : rh_serial_default(opt.common.eeprom, 0);
    if (rh_serial_provision(&file, stored, EEPROM_BYTES - RH_SERIAL_BYTES, serial) < 0)
        exit(1);
    avr_eeprom_desc_t d = {.ee = stored, .offset = 0, .size = EEPROM_BYTES};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &d);
}

void eeprom_store(void) {
    uint8_t now[EEPROM_BYTES];
    avr_eeprom_desc_t d = {.ee = now, .offset = 0, .size = EEPROM_BYTES};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &d);
    rh_eeprom_file_sync(&file, now, stored, sizeof now);
    eeprom_dirty = 0;
}
