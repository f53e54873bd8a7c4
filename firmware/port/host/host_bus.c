/* host_bus.c - pseudo-terminal and wire queue of beacon-sim (see host_bus.h). */
#include "host_bus.h"

int hb_bus_open(hb_bus *bus, hb_beacon *beacons, int count, int with_pty) {
    bus->pty.master_fd = -1;
    bus->free_tick = 0;
    bus->head = bus->tail = 0;
    bus->beacons = beacons;
    bus->count = count;
    bus->dropped = 0;
    /* raw at once: every bus byte goes to the master, and a cooked slave would echo it back */
    return with_pty ? rh_pty_open(&bus->pty, "beacon-sim", 1) : 0;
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
        if (w->src != HB_SRC_HOST && bus->pty.master_fd >= 0) {
            out[nout++] = w->byte;
            if (nout == sizeof out) { /* without a host the bytes are lost */
                rh_pty_write(&bus->pty, out, nout);
                nout = 0;
            }
        }
        bus->head++;
    }
    if (nout)
        rh_pty_write(&bus->pty, out, nout);
}

int hb_bus_read_host(hb_bus *bus, uint64_t now) {
    uint8_t buf[512];
    ssize_t n = rh_pty_read(&bus->pty, buf, sizeof buf);
    if (n > 0) {
        uint64_t ct = bus->count ? hb_char_ticks(&bus->beacons[0]) : 1;
        hb_bus_send(bus, HB_SRC_HOST, buf, (uint32_t)n, now, ct);
    }
    return (int)n;
}

void hb_bus_close(hb_bus *bus) {
    rh_pty_close(&bus->pty);
}
