/* host_bus.c - pseudo-terminal and wire queue of beacon-sim (see host_bus.h). */
#define _XOPEN_SOURCE 600
#define _DEFAULT_SOURCE
#include "host_bus.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

int hb_bus_open(hb_bus *bus, hb_beacon *beacons, int count, int with_pty) {
    bus->master_fd = -1;
    bus->slave_name[0] = '\0';
    bus->free_tick = 0;
    bus->head = bus->tail = 0;
    bus->beacons = beacons;
    bus->count = count;
    bus->dropped = 0;
    if (!with_pty)
        return 0;
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) {
        fprintf(stderr, "beacon-sim: cannot create a pseudo-terminal: %s\n", strerror(errno));
        if (fd >= 0)
            close(fd);
        return -1;
    }
    const char *name = ptsname(fd);
    if (!name || strlen(name) >= sizeof bus->slave_name) {
        fprintf(stderr, "beacon-sim: ptsname failed\n");
        close(fd);
        return -1;
    }
    strcpy(bus->slave_name, name);
    /* Raw mode on the slave side so no byte is translated or echoed before the host sets it up. */
    int s = open(name, O_RDWR | O_NOCTTY);
    if (s >= 0) {
        struct termios t;
        if (tcgetattr(s, &t) == 0) {
            cfmakeraw(&t);
            tcsetattr(s, TCSANOW, &t);
        }
        close(s);
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    bus->master_fd = fd;
    return 0;
}

void hb_bus_send(hb_bus *bus, int src, const uint8_t *data, uint32_t n, uint64_t now,
                 uint64_t char_ticks) {
    uint64_t t = bus->free_tick > now ? bus->free_tick : now;
    for (uint32_t i = 0; i < n; i++) {
        if (bus->tail - bus->head >= HB_BUS_QUEUE) {
            bus->dropped++;
            continue;
        }
        t += char_ticks;
        hb_wire_byte *w = &bus->q[bus->tail & (HB_BUS_QUEUE - 1)];
        w->tick = t;
        w->src = (int16_t)src;
        w->byte = data[i];
        bus->tail++;
    }
    if (t > bus->free_tick)
        bus->free_tick = t;
}

uint64_t hb_bus_next(const hb_bus *bus) {
    return bus->head == bus->tail ? UINT64_MAX : bus->q[bus->head & (HB_BUS_QUEUE - 1)].tick;
}

void hb_bus_deliver(hb_bus *bus, uint64_t t) {
    uint8_t out[256];
    uint32_t nout = 0;
    while (bus->head != bus->tail) {
        hb_wire_byte *w = &bus->q[bus->head & (HB_BUS_QUEUE - 1)];
        if (w->tick > t)
            break;
        for (int i = 0; i < bus->count; i++)
            if (i != w->src)
                hb_rx(&bus->beacons[i], w->byte, w->tick);
        if (w->src != HB_SRC_HOST && bus->master_fd >= 0) {
            out[nout++] = w->byte;
            if (nout == sizeof out) {
                if (write(bus->master_fd, out, nout) < 0) { /* no host: the bytes are lost */
                }
                nout = 0;
            }
        }
        bus->head++;
    }
    if (nout && bus->master_fd >= 0) {
        if (write(bus->master_fd, out, nout) < 0) {
        }
    }
}

int hb_bus_read_host(hb_bus *bus, uint64_t now) {
    if (bus->master_fd < 0)
        return -1;
    uint8_t buf[512];
    ssize_t n = read(bus->master_fd, buf, sizeof buf);
    if (n > 0) {
        uint64_t ct = bus->count ? hb_char_ticks(&bus->beacons[0]) : 1;
        hb_bus_send(bus, HB_SRC_HOST, buf, (uint32_t)n, now, ct);
        return (int)n;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR))
        return 0;
    return -1; /* EIO: nobody has the slave side open */
}

void hb_bus_close(hb_bus *bus) {
    if (bus->master_fd >= 0)
        close(bus->master_fd);
    bus->master_fd = -1;
}
