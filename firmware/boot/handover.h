/* handover.h - how the application hands the UART over to the bootloader (firmware/boot).
 *
 * The application's reboot_to_bootloader command writes this block at the start of SRAM and lets
 * the watchdog reset the MCU. SRAM keeps its content through a watchdog reset (the I/O registers,
 * GPIOR included, do not), and the bootloader keeps its own variables off these bytes (boot.mk:
 * no .data/.bss, stack at the top of RAM). The bootloader takes the block only after a watchdog
 * reset, clears it at once, and then answers STK500v1 (until it is done or idle for
 * RD_BOOT_IDLE_S); any other reset starts a valid application straight away. The beacon's Modbus
 * address (and its complement) make a stale or random block useless.
 */
#ifndef RD_BOOT_HANDOVER_H
#define RD_BOOT_HANDOVER_H

#include <stdint.h>

#define RD_BOOT_HANDOVER_ADDR 0x0100u /* RAMSTART of the ATmega328P */
#define RD_BOOT_HANDOVER_MAGIC 0xB007u

typedef struct rd_boot_handover {
    uint16_t magic;      /* RD_BOOT_HANDOVER_MAGIC */
    uint8_t address;     /* the beacon's Modbus address */
    uint8_t address_inv; /* ~address */
} rd_boot_handover;

#define RD_BOOT_HANDOVER ((volatile rd_boot_handover *)RD_BOOT_HANDOVER_ADDR)

#endif
