/* port.h - everything the portable core needs from a board, reached through function pointers.
 *
 * The core never includes MCU headers. A port (port/avr, port/host) fills one rd_port and passes it
 * to rd_app_init(). Times are given to the core by the port: UART bytes carry their arrival time,
 * and the main loop passes "now"; LED edges are absolute timer ticks (uint32_t, wrapping).
 */
#ifndef RD_PORT_H
#define RD_PORT_H

#include <stdint.h>

/* One classic CAN data or remote frame (11-bit identifier), for the CAN variant (canopen.h). */
typedef struct rd_can_frame {
    uint16_t id;
    uint8_t dlc; /* 0..8 */
    uint8_t rtr; /* 1: remote frame (no data) */
    uint8_t data[8];
} rd_can_frame;

typedef struct rd_port {
    void *ctx;
    uint16_t eeprom_size; /* bytes */
    uint8_t (*eeprom_read)(void *ctx, uint16_t addr);
    /* One byte; the port may lose power after any call (power-cut tests count these calls). */
    void (*eeprom_write)(void *ctx, uint16_t addr, uint8_t value);
    /* Send one whole frame; the port asserts RS-485 DE before the first bit and releases it
     * after the last stop bit has left the shift register. */
    void (*uart_send)(void *ctx, const uint8_t *data, uint16_t len);
    /* parity: 0 none (2 stop bits), 1 odd, 2 even (1 stop bit), as the Modbus serial line spec
     * asks. */
    void (*uart_config)(void *ctx, uint32_t baud, uint8_t parity);
    void (*set_osccal)(void *ctx, uint8_t value); /* internal RC trim; no-op on crystal boards */
    void (*reboot)(void *ctx);                    /* watchdog reset; does not return on hardware */
    /* Command reboot_to_bootloader: leave the handover block for this beacon's `address`
     * (firmware/boot/handover.h) and reset into the bootloader; NULL: no bootloader (refused). */
    void (*reboot_to_bootloader)(void *ctx, uint8_t address);
    /* Timer tick rate (edge ticks per second); 0 means RD_REG_CLOCK_HZ (16 MHz, registers.h). */
    uint32_t tick_hz;
    /* The MCU's own unique serial number (AVR: signature row), used when the EEPROM serial area
     * (RD_CRED_SERIAL_EEPROM, written by the flasher) is blank; NULL: none. */
    void (*read_serial)(void *ctx, uint8_t out[8]);
    /* CAN variant only (RD_BUS_CAN): queue one frame for transmission (the controller retries
     * until it is acknowledged or the node goes bus-off); set the bit rate (bit/s). */
    void (*can_send)(void *ctx, const rd_can_frame *f);
    void (*can_config)(void *ctx, uint32_t bitrate);
} rd_port;

/* One LED edge: at timer tick `tick` the channel's level becomes `level` (0 or 1). */
typedef struct rd_edge {
    uint32_t tick;
    uint8_t level;
} rd_edge;

enum { RD_CH_RING = 0, RD_CH_DOT = 1, RD_CHANNELS = 2 };

#endif
