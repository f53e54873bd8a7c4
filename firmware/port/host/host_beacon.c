/* host_beacon.c - one simulated beacon: host port callbacks, EEPROM file, edges, trace. */
#define _POSIX_C_SOURCE 200809L
#include "host_beacon.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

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
    if (b->eeprom_fd >= 0 && pwrite(b->eeprom_fd, &value, 1, addr) != 1)
        fprintf(stderr, "beacon-sim: EEPROM write failed: %s\n", strerror(errno));
    if (hb_on_eeprom_write)
        hb_on_eeprom_write(b, addr);
}

static void port_uart_send(void *ctx, const uint8_t *data, uint16_t len) {
    hb_beacon *b = (hb_beacon *)ctx;
    if (b->bus)
        hb_bus_send(b->bus, b->index, data, len, b->now, hb_char_ticks(b));
}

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
    memset(b->eeprom, 0xFF, sizeof b->eeprom);
    b->eeprom_fd = -1;
    if (!path)
        return 0;
    int fd = open(path, O_RDWR | O_CREAT, 0644);
    if (fd < 0) {
        fprintf(stderr, "beacon-sim: %s: cannot open EEPROM file: %s\n", path, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(fd, &st) != 0) {
        close(fd);
        return -1;
    }
    if (st.st_size == 0) { /* new file: an erased EEPROM */
        if (pwrite(fd, b->eeprom, sizeof b->eeprom, 0) != (ssize_t)sizeof b->eeprom) {
            fprintf(stderr, "beacon-sim: %s: cannot initialise EEPROM file\n", path);
            close(fd);
            return -1;
        }
    } else if (st.st_size != HB_EEPROM_SIZE) {
        fprintf(stderr, "beacon-sim: %s: EEPROM file has %lld bytes, expected %u\n", path,
                (long long)st.st_size, HB_EEPROM_SIZE);
        close(fd);
        return -1;
    } else if (pread(fd, b->eeprom, sizeof b->eeprom, 0) != (ssize_t)sizeof b->eeprom) {
        fprintf(stderr, "beacon-sim: %s: cannot read EEPROM file\n", path);
        close(fd);
        return -1;
    }
    b->eeprom_fd = fd;
    return 0;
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
    b->port.uart_send = port_uart_send;
    b->port.uart_config = port_uart_config;
    b->port.set_osccal = port_set_osccal;
    b->port.reboot = port_reboot;
    b->port.tick_hz = b->tick_hz;
    b->boot_tick = now;
    b->now = now;
    b->reboot_requested = 0;
    rd_app_init(&b->app, &b->port);
    for (uint8_t ch = 0; ch < 2; ch++) {
        b->edge_last32[ch] = 0;
        b->edge_base[ch] = now;
        fetch(b, ch);
    }
}

/* floor(tick * 10^9 / clock + 1/2) without overflow (SPEC §5). */
static uint64_t tick_to_ns(uint64_t tick, uint32_t clock) {
    uint64_t q = tick / clock, r = tick % clock;
    return q * 1000000000ull + (2u * r * 1000000000ull + clock) / (2u * (uint64_t)clock);
}

int hb_trace_open(hb_beacon *b, const char *path) {
    size_t n = strlen(path);
    b->trace_path = strdup(path);
    b->trace_part = (char *)malloc(n + 6);
    if (!b->trace_path || !b->trace_part)
        return -1;
    memcpy(b->trace_part, path, n);
    memcpy(b->trace_part + n, ".part", 6);
    b->trace = fopen(b->trace_part, "w");
    if (!b->trace) {
        fprintf(stderr, "beacon-sim: %s: cannot write trace: %s\n", path, strerror(errno));
        return -1;
    }
    const rd_config *c = &b->app.live;
    fprintf(b->trace, "# ringdot edge trace source=beacon-sim beacon=%d\n", b->index + 1);
    fprintf(b->trace, "# clock_hz=%lu address=%u\n", (unsigned long)b->tick_hz,
            (unsigned)c->modbus_address);
    fprintf(b->trace, "# coding=%s id=%u bits=%u header=%s led_keys=%s\n",
            rd_coding_name(c->coding), (unsigned)c->beacon_id, (unsigned)c->id_bits,
            rd_header_name(c->header), rd_keys_name(c->led_keys));
    fprintf(
        b->trace, "# symbol_period_q16=%llu carrier_n=%u hf_half_period=%u fps_nominal=%u.%02u\n",
        (unsigned long long)c->symbol_period, (unsigned)c->carrier_n, (unsigned)c->hf_half_period,
        (unsigned)(c->fps_nominal / 100u), (unsigned)(c->fps_nominal % 100u));
    fprintf(b->trace, "# program_error=%u\n", (unsigned)b->app.program_error);
    return 0;
}

static void trace_row(hb_beacon *b, uint64_t t) {
    if (b->trace)
        fprintf(b->trace, "%llu %u %u\n", (unsigned long long)tick_to_ns(t, b->tick_hz),
                b->level[0], b->level[1]);
    b->traced_any = 1;
}

uint64_t hb_next_edge(const hb_beacon *b) {
    return b->edge_tick[0] < b->edge_tick[1] ? b->edge_tick[0] : b->edge_tick[1];
}

void hb_run_edges(hb_beacon *b, uint64_t t) {
    for (;;) {
        uint64_t te = hb_next_edge(b);
        if (te > t)
            return;
        uint8_t r = b->level[0], d = b->level[1];
        for (uint8_t ch = 0; ch < 2; ch++)
            if (b->edge_tick[ch] == te) {
                b->level[ch] = b->edge_level[ch];
                fetch(b, ch);
            }
        if (!b->traced_any || r != b->level[0] || d != b->level[1])
            trace_row(b, te);
    }
}

static uint32_t to_us(const hb_beacon *b, uint64_t t) {
    return (uint32_t)((t - b->boot_tick) * 1000000u / b->tick_hz);
}

void hb_poll(hb_beacon *b, uint64_t now) {
    b->now = now;
    rd_app_poll(&b->app, to_us(b, now));
    if (b->reboot_requested)
        hb_boot(b, now); /* watchdog reset: the program restarts with tick 0 = now */
}

void hb_rx(hb_beacon *b, uint8_t byte, uint64_t t) {
    b->now = t;
    rd_app_rx(&b->app, byte, to_us(b, t));
}

void hb_flush(hb_beacon *b) {
    if (b->trace)
        fflush(b->trace);
}

void hb_close(hb_beacon *b) {
    if (b->trace) {
        int bad = fclose(b->trace) != 0;
        b->trace = NULL;
        if (bad || rename(b->trace_part, b->trace_path) != 0)
            fprintf(stderr, "beacon-sim: %s: cannot finish trace: %s\n", b->trace_path,
                    strerror(errno));
    }
    free(b->trace_path);
    free(b->trace_part);
    b->trace_path = b->trace_part = NULL;
    if (b->eeprom_fd >= 0)
        close(b->eeprom_fd);
    b->eeprom_fd = -1;
}
