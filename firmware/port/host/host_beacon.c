/* host_beacon.c - one simulated beacon: host port callbacks, EEPROM file, edges, trace. */
#define _POSIX_C_SOURCE 200809L
#include "host_beacon.h"

#include <string.h>

#include "encoder.h"
#include "host_bus.h"

hb_write_hook hb_on_eeprom_write;

static uint8_t port_eeprom_read(void *ctx, uint16_t addr) {
    hb_beacon *b = (hb_beacon *)ctx;
    return addr < HB_EEPROM_SIZE ? b->eeprom[addr] : 0xFF;
}

static void port_eeprom_write(void *ctx, uint16_t addr, uint8_t value) {
    hb_beacon *b = (hb_beacon *)ctx;
    if (addr >= HB_EEPROM_SIZE)
        return;
    b->eeprom[addr] = value;
    rh_eeprom_file_write(&b->eeprom_file, addr, &value, 1);
    if (hb_on_eeprom_write)
        hb_on_eeprom_write(b, addr);
}

#ifndef RD_BUS_CAN /* the CAN variant's frames go through setup_port's can_send */
static void port_uart_send(void *ctx, const uint8_t *data, uint16_t len) {
    hb_beacon *b = (hb_beacon *)ctx;
    if (b->bus)
        hb_bus_send(b->bus, b->index, data, len, b->now, hb_char_ticks(b));
}
#endif

static void port_uart_config(void *ctx, uint32_t baud, uint8_t parity) {
    hb_beacon *b = (hb_beacon *)ctx;
    b->baud = baud ? baud : 19200;
    b->parity = parity;
}

static void port_set_osccal(void *ctx, uint8_t value) {
    (void)ctx; /* the simulated clock is exact; the trim has no effect */
    (void)value;
}

static void port_reboot(void *ctx) {
    ((hb_beacon *)ctx)->reboot_requested = 1;
}

uint64_t hb_char_ticks(const hb_beacon *b) {
    uint32_t baud = b->baud ? b->baud : 19200;
    return ((uint64_t)b->tick_hz * 11u + baud / 2u) / baud;
}

int hb_eeprom_open(hb_beacon *b, const char *path) {
    return rh_eeprom_file_open(&b->eeprom_file, "beacon-sim", path, b->eeprom, sizeof b->eeprom);
}

static void fetch(hb_beacon *b, uint8_t ch) {
    rd_edge e = rd_app_next_edge(&b->app, ch);
    b->edge_base[ch] += (uint32_t)(e.tick - b->edge_last32[ch]);
    b->edge_last32[ch] = e.tick;
    b->edge_tick[ch] = b->edge_base[ch];
    b->edge_level[ch] = e.level;
}

void hb_boot(hb_beacon *b, uint64_t now) {
    b->port.ctx = b;
    b->port.eeprom_size = HB_EEPROM_SIZE;
    b->port.eeprom_read = port_eeprom_read;
    b->port.eeprom_write = port_eeprom_write;
#ifndef RD_BUS_CAN
    b->port.uart_send = port_uart_send;
#endif
    b->port.uart_config = port_uart_config;
    b->port.set_osccal = port_set_osccal;
    b->port.reboot = port_reboot;
    b->port.tick_hz = b->tick_hz;
    b->boot_tick = now;
    b->now = now;
    b->reboot_requested = 0;
    if (b->setup_port)
        b->setup_port(b);
    rd_app_init(&b->app, &b->port);
    for (uint8_t ch = 0; ch < 2; ch++) {
        b->edge_last32[ch] = 0;
        b->edge_base[ch] = now;
        fetch(b, ch);
    }
}

int hb_trace_open(hb_beacon *b, const char *path) {
    if (rh_trace_open(&b->trace, "beacon-sim", path, b->tick_hz) != 0)
        return -1;
    const rd_config *c = &b->app.live;
    rh_trace_config tc = {
        .address = c->modbus_address,
        .coding = rd_coding_name(c->coding),
        .header = rd_header_name(c->header),
        .led_keys = rd_keys_name(c->led_keys),
        .beacon_id = c->beacon_id,
        .id_bits = c->id_bits,
        .symbol_period_q16 = c->symbol_period,
        .carrier_n = c->carrier_n,
        .hf_half_period = c->hf_half_period,
        .fps_nominal_centi = c->fps_nominal,
        .program_error = b->app.program_error,
    };
    /* every beacon boots at virtual tick 0, which is its program tick 0 */
    rh_trace_header(&b->trace, "beacon-sim", b->index + 1, 0, &tc);
    return 0;
}

uint64_t hb_next_edge(const hb_beacon *b) {
    return b->edge_tick[0] < b->edge_tick[1] ? b->edge_tick[0] : b->edge_tick[1];
}

void hb_run_edges(hb_beacon *b, uint64_t t) {
    for (;;) {
        uint64_t te = hb_next_edge(b);
        if (te > t)
            return;
        for (uint8_t ch = 0; ch < 2; ch++)
            if (b->edge_tick[ch] == te) {
                b->level[ch] = b->edge_level[ch];
                fetch(b, ch);
            }
        rh_trace_levels(&b->trace, te, b->level[0], b->level[1]);
    }
}

static uint32_t to_us(const hb_beacon *b, uint64_t t) {
    return (uint32_t)((t - b->boot_tick) * 1000000u / b->tick_hz);
}

void hb_poll(hb_beacon *b, uint64_t now) {
    b->now = now;
    rd_app_poll(&b->app, to_us(b, now));
    if (b->reboot_requested) {
        b->reboots++;
        hb_boot(b, now); /* watchdog reset: the program restarts with tick 0 = now */
    }
}

#ifndef RD_BUS_CAN
void hb_rx(hb_beacon *b, uint8_t byte, uint64_t t) {
    b->now = t;
    rd_app_rx(&b->app, byte, to_us(b, t));
}
#endif

void hb_flush(hb_beacon *b) {
    rh_trace_flush(&b->trace);
}

void hb_close(hb_beacon *b, uint64_t end) {
    if (b->trace.f) {
        rh_trace_summary(&b->trace, "end_ns", rh_ns_of_ticks(end, b->tick_hz));
        rh_trace_summary(&b->trace, "resets", b->reboots);
    }
    rh_trace_close(&b->trace);
    rh_eeprom_file_close(&b->eeprom_file);
}
