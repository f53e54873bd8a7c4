/* slcan.h - the host side of the simulated CAN bus: a USB-CAN adapter speaking the SLCAN
 * (Lawicel) ASCII protocol, as python-can's `slcan` interface and slcand expect.
 *
 * Commands end with CR; the adapter answers CR (done) or BEL (refused):
 *   Sn      bit rate n (0 10k, 1 20k, 2 50k, 3 100k, 4 125k, 5 250k, 6 500k, 7 800k, 8 1M), closed
 * only sXXYY   BTR0/BTR1 (SJA1000 registers, 8 MHz): accepted, the rate is kept O / L   open (L:
 * listen only, nothing is sent) / C close tIIILDD..  rIIIL  TIIIIIIIILDD..  RIIIIIIIIL   send a
 * standard / remote / extended frame (answered 'z' / 'Z' + CR while open); extended frames are not
 * on this bus V, v, N version, serial; F status flags; Z, M, m, X, Q: accepted and ignored An empty
 * command (a lone CR, which python-can sends for "no data bit rate") is answered CR. Received
 * frames go to the host as tIIILDD..CR (rIIIL for remote frames), upper-case hex.
 */
#ifndef RD_HARNESS_SLCAN_H
#define RD_HARNESS_SLCAN_H

#include <stddef.h>
#include <stdint.h>

#include "port.h"

typedef struct rh_slcan_io {
    void *ctx;
    void (*reply)(void *ctx, const char *text, size_t n); /* to the host */
    void (*send)(void *ctx, const rd_can_frame *f);       /* onto the bus */
    void (*bitrate)(void *ctx, uint32_t bitrate);         /* the adapter's controller rate */
} rh_slcan_io;

typedef struct rh_slcan {
    char line[40]; /* command being received ('T' + 8 + 1 + 16 fits) */
    uint8_t len;
    uint8_t overflow; /* the command was too long: refuse it at its CR */
    uint8_t open;
    uint8_t listen_only;
    uint32_t bitrate;
    uint64_t commands, refused;
} rh_slcan;

void rh_slcan_init(rh_slcan *s, uint32_t bitrate);

/* Bytes the host wrote. */
void rh_slcan_input(rh_slcan *s, const uint8_t *data, size_t n, const rh_slcan_io *io);

/* The text of a received frame (at most 27 bytes with its CR); returns its length. */
size_t rh_slcan_format(const rd_can_frame *f, char *out);

/* Bit rate of "Sn", 0 if n is no valid code. */
uint32_t rh_slcan_bitrate(char code);

#endif
