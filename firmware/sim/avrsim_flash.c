/* avrsim_flash.c - the flash memory in a file (--flash FILE), so a power cut keeps what the
 * bootloader wrote.
 *
 * A missing or empty file starts from what --elf and --bootloader loaded and is written at once; an
 * existing one is the flash as the last run left it (and replaces those images). Self-programming
 * (SPM page erase and write, simavr's avr_flash) changes avr->flash; each slice the changed bytes
 * go to the file (harness/eeprom_file.h stores them byte-wise), so a killed simulator leaves the
 * pages written up to its last slice.
 */
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "avrsim.h"
#include "eeprom_file.h"

#define FLASH_BYTES RD_BOARD_FLASH_BYTES

static rh_eeprom_file file = {.fd = -1};
static uint8_t stored[FLASH_BYTES]; /* what the file holds */

void flash_file_load(void) {
    if (!opt.flash_file)
        return;
    struct stat st;
    int existed = stat(opt.flash_file, &st) == 0 && st.st_size > 0;
    if (rh_eeprom_file_open(&file, PROG, opt.flash_file, stored, sizeof stored) != 0)
        exit(RH_EXIT_USAGE);
    if (existed)
        memcpy(avr->flash, stored, sizeof stored);
    else
        flash_file_store();
}

void flash_file_store(void) {
    if (file.fd < 0 || memcmp(avr->flash, stored, sizeof stored) == 0)
        return;
    if (rh_eeprom_file_sync(&file, avr->flash, stored, sizeof stored) != 0)
        exit(1);
}
