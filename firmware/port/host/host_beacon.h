/* host_beacon.h - one simulated beacon of beacon-sim: the real core (rd_app) on a host port.
 *
 * The port keeps the beacon's timer in virtual ticks of the simulation (64-bit, never wrapping),
 * with the beacon's own tick 0 at its last boot. EEPROM is an in-memory image mirrored byte by
 * byte to a file (pwrite per eeprom_write, so a simulated power cut leaves exactly the bytes
 * written so far). UART frames the core sends are handed to the bus (host_bus.h). LED edges are
 * pulled from rd_app_next_edge() one at a time per channel, like the AVR compare interrupt does,
 * and the level changes go to the beacon's edge trace (harness/trace_writer.h, SPEC §5).
 */
#ifndef RD_HOST_BEACON_H
#define RD_HOST_BEACON_H

#include <stdint.h>

#include "app.h"
#include "eeprom_file.h"
#include "port.h"
#include "trace_writer.h"

#define HB_EEPROM_SIZE 1024u

struct hb_bus;

typedef struct hb_beacon {
    int index; /* position on the bus, 0-based */
    rd_port port;
    rd_app app;
    uint8_t eeprom[HB_EEPROM_SIZE];
    rh_eeprom_file eeprom_file;
    struct hb_bus *bus;
    uint32_t tick_hz;
    uint64_t boot_tick;    /* virtual tick of the beacon's timer tick 0 */
    uint64_t edge_tick[2]; /* pending edge of each channel, virtual ticks */
    uint8_t edge_level[2];
    uint32_t edge_last32[2]; /* last edge tick as the core gave it (beacon timer, wrapping) */
    uint64_t edge_base[2];   /* virtual tick of edge_last32 */
    uint8_t level[2];        /* present LED levels */
    uint32_t baud;           /* from uart_config */
    uint8_t parity;
    uint8_t reboot_requested;
    uint64_t now;     /* virtual tick of the current callback */
    unsigned reboots; /* watchdog resets since power-on (trace summary) */
    rh_trace trace;   /* closed (f == NULL) without --trace */
    /* Called by hb_boot() before the core starts: the CAN simulator (can_sim.c) adds its port
     * callbacks here; `user` is its per-beacon data. */
    void (*setup_port)(struct hb_beacon *b);
    void *user;
} hb_beacon;

/* Callback from the port's eeprom_write: counts writes for power-cut injection (host_sim). */
typedef void (*hb_write_hook)(hb_beacon *b, uint16_t addr);
extern hb_write_hook hb_on_eeprom_write;

/* Opens (or creates, 0xFF-filled) the EEPROM file; path NULL = memory only. Returns 0 or -1 with
 * a message on stderr. */
int hb_eeprom_open(hb_beacon *b, const char *path);

/* Boots (or reboots) the beacon at virtual tick `now`: rd_app_init, first edge of each channel. */
void hb_boot(hb_beacon *b, uint64_t now);

/* Opens the trace file and writes its header (the live config after boot). 0 or -1. */
int hb_trace_open(hb_beacon *b, const char *path);

/* Applies every LED edge at or before virtual tick `t` (writes trace rows). */
void hb_run_edges(hb_beacon *b, uint64_t t);

/* Earliest pending edge, virtual ticks. */
uint64_t hb_next_edge(const hb_beacon *b);

/* Main-loop step at virtual tick `now`; handles a requested reboot. */
void hb_poll(hb_beacon *b, uint64_t now);

#ifndef RD_BUS_CAN
/* A received UART byte whose stop bit ended at virtual tick `t`. */
void hb_rx(hb_beacon *b, uint8_t byte, uint64_t t);
#endif

/* Finishes the trace (summary lines: end_ns of virtual tick `end`, resets; rename), closes files.
 */
void hb_close(hb_beacon *b, uint64_t end);

/* Flushes the trace to its .part file (used before a power-cut exit). */
void hb_flush(hb_beacon *b);

/* One 11-bit UART character at the beacon's baud, in ticks. */
uint64_t hb_char_ticks(const hb_beacon *b);

#endif
