/* pty.h - the pseudo-terminal a simulator offers as its RS-485 port (--uart-pty).
 *
 * The master side is non-blocking. `raw` puts the slave's line discipline in raw mode at once, so
 * nothing the beacon sends before a host opens the port is echoed back into the bus (beacon-sim
 * writes every bus byte to the master). Without it the slave keeps a new pty's settings, which
 * rh_pty_restore_fresh() re-establishes while no host has the port open (beacon-avrsim).
 */
#ifndef RD_HARNESS_PTY_H
#define RD_HARNESS_PTY_H

#include <stddef.h>
#include <sys/types.h>
#include <termios.h>

typedef struct rh_pty {
    int master_fd; /* -1: closed */
    char slave_name[128];
    struct termios fresh; /* the slave's settings when it was created */
} rh_pty;

/* Creates the pty. 0, or -1 with a one-line message on stderr. */
int rh_pty_open(rh_pty *p, const char *prog, int raw);

/* Prints the first stdout line 'pty: /dev/pts/N' and flushes it. */
void rh_pty_announce(const rh_pty *p);

/* 1 when a host has the slave open (the master sees no hang-up). */
int rh_pty_host_attached(const rh_pty *p);

/* While no host has the port open: puts the slave back to a new pty's settings. This kernel's pty
 * refuses a tcsetattr() whose only change is a bit it does not implement (PARENB: 8E1, the Modbus
 * default), so a host reopening with its previous settings would fail; from the fresh settings its
 * tcsetattr() changes the line discipline flags too and succeeds. Termios requests on the master
 * act on the slave, so this does not open the slave. */
void rh_pty_restore_fresh(rh_pty *p);

/* Non-blocking read of what the host wrote: bytes read, 0 if none, -1 if no host has it open. */
ssize_t rh_pty_read(rh_pty *p, void *buf, size_t n);

/* Non-blocking write towards the host: bytes written, 0 when the pty is full, -1 without a host
 * (the bytes are lost, as on a bus nobody listens to). */
ssize_t rh_pty_write(rh_pty *p, const void *buf, size_t n);

void rh_pty_close(rh_pty *p);

#endif
