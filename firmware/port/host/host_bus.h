/* host_bus.h - the simulated RS-485 bus of beacon-sim: a pseudo-terminal for the host side and a
 * time-ordered queue of bytes on the wire.
 *
 * Every byte occupies the bus for one 11-bit character time at the sender's baud and is received
 * by everyone else when its stop bit ends; bytes queue behind each other (the bus is half duplex).
 * Bytes the host writes to the pty are put on the wire when they are read, paced at character
 * timing; bytes the beacons send reach the pty (and the other beacons) at the end of each stop bit.
 */
#ifndef RD_HOST_BUS_H
#define RD_HOST_BUS_H

#include <stdint.h>

#include "host_beacon.h"
#include "pty.h"

#define HB_BUS_QUEUE 8192u /* bytes on the wire at once (power of two) */
#define HB_SRC_HOST (-1)

typedef struct hb_wire_byte {
    uint64_t tick; /* end of the stop bit */
    int16_t src;   /* beacon index or HB_SRC_HOST */
    uint8_t byte;
} hb_wire_byte;

typedef struct hb_bus {
    rh_pty pty;         /* master_fd -1 without --uart-pty */
    uint64_t free_tick; /* the wire is busy until this tick */
    hb_wire_byte q[HB_BUS_QUEUE];
    uint32_t head, tail;
    hb_beacon *beacons;
    int count;
    uint64_t dropped; /* bytes lost because the queue was full */
} hb_bus;

/* Creates the pty (raw mode) when `with_pty`; returns 0 or -1 with a message on stderr. */
int hb_bus_open(hb_bus *bus, hb_beacon *beacons, int count, int with_pty);

/* Queues `n` bytes sent by `src` (beacon index or HB_SRC_HOST) starting at tick `now`, each taking
 * `char_ticks`. */
void hb_bus_send(hb_bus *bus, int src, const uint8_t *data, uint32_t n, uint64_t now,
                 uint64_t char_ticks);

/* Tick of the next byte to deliver, UINT64_MAX if none. */
uint64_t hb_bus_next(const hb_bus *bus);

/* Delivers every queued byte whose stop bit ends at or before `t`. */
void hb_bus_deliver(hb_bus *bus, uint64_t t);

/* Reads what the host wrote to the pty (non-blocking) and queues it from tick `now`. Returns the
 * number of bytes read, 0 if none, -1 if no host has the pty open. */
int hb_bus_read_host(hb_bus *bus, uint64_t now);

void hb_bus_close(hb_bus *bus);

#endif
