/* image_trailer.h - the 16 bytes at the end of the application area (RD_BOARD_TRAILER_ADDR, just
 * below the boot section) that make an application image startable.
 *
 * Written by the build (ringdot.device.app_image stamps beacon.hex), checked by the bootloader
 * before every start: magic, length <= RD_BOARD_TRAILER_ADDR, variant == RD_BOARD_VARIANT_ID and
 * crc == CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF) over flash[0, length) followed by the
 * trailer's first 14 bytes. All fields little-endian.
 */
#ifndef RD_BOOT_IMAGE_TRAILER_H
#define RD_BOOT_IMAGE_TRAILER_H

#include <stdint.h>

#define RD_TRAILER_MAGIC 0x50414452UL /* "RDAP" */

typedef struct rd_image_trailer {
    uint32_t magic;       /* RD_TRAILER_MAGIC */
    uint16_t length;      /* image bytes from address 0 covered by crc */
    uint16_t version;     /* firmware version, major * 256 + minor (= input register fw_version) */
    uint16_t variant;     /* board + bus variant (board.yaml boot.variant_id) */
    uint16_t reserved[2]; /* 0 */
    uint16_t crc;
} rd_image_trailer;

#endif
