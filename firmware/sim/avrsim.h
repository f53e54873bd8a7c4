/* avrsim.h - beacon-avrsim: the real ATmega328P beacon ELF (and optionally optiboot) in simavr.
 *
 * One file per job:
 *   avrsim_main.c    options, set-up and the run loop (slices of 1 ms simulated time)
 *   avrsim_pins.c    LED output model (compare latch / PORTB) and the streamed edge trace
 *   avrsim_hooks.c   register write hooks (Timer1 control, FOC, EEPROM, configuration notes), reset
 *   avrsim_uart.c    USART0 <-> pty wire model, DTR auto-reset emulation, RS-485 DE
 *   avrsim_eeprom.c  the EEPROM file
 *   avrsim_hex.c     Intel HEX loader (bootloader, or an application .hex)
 *   avrsim_flash.c   the flash in a file (--flash): what SPM wrote survives a power cut
 *   avrsim_bus.c     --count N: N beacons (child processes) on one simulated RS-485 bus
 * Shared with beacon-sim: firmware/harness (trace writer, pty, EEPROM file, common options).
 */
#ifndef RD_AVRSIM_H
#define RD_AVRSIM_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "sim_avr.h"

#include "board.h"
#include "port.h"
#include "sim_options.h"
#include "trace_writer.h"

#define PROG "beacon-avrsim"
#define CLOCK_HZ RD_BOARD_CLOCK_HZ
#define EEPROM_BYTES RD_BOARD_EEPROM_BYTES

/* ATmega328P data-space addresses (datasheet register summary). */
enum {
    A_PORTB = 0x25,
    A_DDRB = 0x24,
    A_EECR = 0x3F,
    A_GPIOR2 = 0x4B,
    A_SPCR = 0x4C,
    A_SPSR = 0x4D,
    A_SPDR = 0x4E,
    A_MCUSR = 0x54,
    A_TCCR1A = 0x80,
    A_TCCR1B = 0x81,
    A_TCCR1C = 0x82,
    A_OCR1AL = 0x88,
    A_OCR1AH = 0x89,
    A_OCR1BL = 0x8A,
    A_OCR1BH = 0x8B,
    A_UCSR0A = 0xC0,
    A_UCSR0C = 0xC2,
    A_UBRR0L = 0xC4,
    A_UBRR0H = 0xC5,
};

#define SLICE_CYCLES 16000u /* 1 ms of simulated time between host-side services */

typedef struct avrsim_options {
    rh_options common; /* --trace --eeprom --duration --realtime --uart-pty */
    const char *elf, *bootloader, *flash_dump, *bus_log, *flash_file;
    int count; /* --count: beacons on the bus (avrsim_bus.c) */
    int rs485; /* --rs485: a byte reaches the bus only while DE is driven */
    double hang_at;
    int reset_on_open, quiet;
    int can;         /* --can: the CAN board's MCP2515 and an SLCAN adapter (avrsim_can.c) */
    int have_serial; /* --serial given */
    int can_bus_fd;  /* --can-bus-fd N (set by the bus process): lock-step link, -1 without */
    uint64_t serial;
} avrsim_options;

extern avrsim_options opt;
extern avr_t *avr;
extern volatile sig_atomic_t stop_requested; /* SIGTERM/SIGINT seen */
extern FILE *bus_log;                        /* --bus-log, NULL without */
extern rh_trace trace;
extern int debug_ocr; /* AVRSIM_DEBUG_OCR=1: compare events and arming latency on stderr */

/* Prints 'beacon-avrsim: MSG: ARG' and exits with status 2 (bad input file). */
void avrsim_die(const char *msg, const char *arg);

/* Simulated time since power-on, ns (the --bus-log time base). */
uint64_t avrsim_ns(uint64_t cycle);

/* --- avrsim_pins.c */
void pins_attach(void);                               /* compare and PORTB notifications */
void pins_update(uint8_t ch, uint64_t cycle);         /* re-evaluate a pin; edge if it changed */
void pins_timer_control(int running, uint64_t cycle); /* Timer1 clock switched on or off */
void pins_force_compare(uint8_t foc_bits, uint64_t cycle); /* FOC1A/FOC1B written */
void pins_ocr_written(uint8_t ch);    /* OCR1xL written: the 16-bit compare value takes effect */
void pins_reset(uint64_t cycle);      /* MCU reset: timer stopped, latches cleared */
void pins_stream(uint64_t cycle);     /* trace every edge that can no longer move */
void pins_finish(void);               /* trace the rest and the run summary */
uint64_t pins_last_match(uint8_t ch); /* cycle of the last compare match */
extern unsigned long pins_missed_compares;
extern unsigned timer_starts;

/* --- avrsim_hooks.c */
void hooks_attach(void);
void hooks_external_reset(void);           /* reset with EXTRF set (DTR auto-reset) */
const rh_trace_config *hooks_config(void); /* newest configuration note, NULL if none yet */
extern unsigned hooks_resets, hooks_notes;
extern int eeprom_dirty;

/* --- avrsim_uart.c */
void uart_attach(void);    /* USART0 notifications; the pty with --uart-pty */
void uart_inject_rx(void); /* called between instructions: the next host byte when it is due */
void uart_service(void);   /* once per slice: pty input, delivered output, host open/close */

/* --- avrsim_can.c: --can, in place of avrsim_uart.c */
void can_attach(void);    /* SPI and /CS notifications; the pty ("slcan: ..." line) */
void can_service(void);   /* once per slice: host input, pending transmissions */
void can_inject_rx(void); /* between instructions: the next host frame when the wire brings it */
void can_finish(void);    /* frame counts on stderr */

/* The lock-step link between a `--can --count N` bus process and its beacons: one message per
 * SOCK_SEQPACKET datagram. The bus grants simulated time slice by slice; a beacon runs to the
 * granted cycle and reports it; so every beacon is at the same simulated time whatever each gets
 * of the CPU, and frames sent in one slice are simultaneous on the bus. */
typedef struct can_link_msg {
    uint8_t kind; /* CAN_LINK_* */
    uint8_t pad[3];
    uint32_t bitrate; /* CAN_LINK_BITRATE */
    uint64_t cycle;   /* GRANT: run to; REACHED: now at; SENT: transmitted at */
    rd_can_frame frame;
} can_link_msg;
enum {
    CAN_LINK_FRAME = 'F',   /* bus -> beacon: a frame on the wire (from the host or a beacon) */
    CAN_LINK_BITRATE = 'B', /* bus -> beacon: the bus's bit rate */
    CAN_LINK_GRANT = 'G',   /* bus -> beacon: run until `cycle` */
    CAN_LINK_SENT = 'S',    /* beacon -> bus: its controller transmitted `frame` */
    CAN_LINK_REACHED = 'R', /* beacon -> bus: `cycle` reached, every frame before it sent */
};
/* Waits for the next grant (frames and bit rate before it are taken in); the granted cycle, or 0
 * when the bus is gone or *stop is set. */
uint64_t can_link_grant(volatile sig_atomic_t *stop);

/* --- avrsim_eeprom.c */
void eeprom_load(void);
void eeprom_store(void);

/* --- avrsim_hex.c: loads an Intel HEX file into flash, returns the lowest address written. */
uint32_t hex_load_into_flash(const char *path);

/* --- avrsim_flash.c */
void flash_file_load(void);  /* after the images are loaded: --flash FILE replaces or stores them */
void flash_file_store(void); /* changed flash bytes to the file */

/* --- avrsim_bus.c: runs `count` beacons (this program with argv per beacon) on one bus:
 * RS-485 (bus_run) or, with --can, CAN behind one SLCAN adapter (can_bus_run). */
int bus_run(int argc, char **argv, int count);
int can_bus_run(int argc, char **argv, int count);

#endif
