/* can_sim.c - beacon-sim-can (run as `beacon-sim --can`): N beacons of the CAN variant (the
 * firmware core built with RD_BUS_CAN) on one simulated CAN bus, with a USB-CAN adapter speaking
 * SLCAN on a pseudo-terminal for the host (first stdout line 'slcan: /dev/pts/N').
 *
 * Time is virtual (timer ticks at 16 MHz) and follows the wall clock, so python-can's `slcan`
 * interface and the `canopen` library talk to it in real time; with --duration and without
 * --realtime it runs as fast as it can (traces only). Every beacon's main loop is polled every
 * 100 us of virtual time; received frames reach the core when they end on the bus.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "can_bus.h"
#include "canopen.h"
#include "host_beacon.h"
#include "pty.h"
#include "registers.h"
#include "sim_options.h"
#include "slcan.h"

#define PROG "beacon-sim --can"
#define POLL_US 100u
#define MAX_BEACONS 127

static const char USAGE[] = /* printf format: %s is RH_OPTIONS_HELP */
    "usage: beacon-sim --can [options]\n"
    "Runs N beacons of the CAN variant (CANopen: NMT, heartbeat, SDO, LSS, EMCY) on one simulated\n"
    "CAN bus; a USB-CAN adapter speaking SLCAN (Lawicel) on a pseudo-terminal connects the host\n"
    "(first stdout line 'slcan: /dev/pts/N'; python-can: interface='slcan', channel=that path).\n"
    "\n"
    "%s"
    "  --count N              N beacons on the bus (1..127); beacon k uses FILE.k for --eeprom "
    "and\n"
    "                         --trace unless the name contains {n}\n"
    "  --serial HEX           serial number of beacon 1 (beacon k: HEX + k - 1) when its EEPROM "
    "has\n"
    "                         none (default 5244000000000001); the LSS serial is its low 32 bits\n"
    "  --bitrate B            the adapter's bit rate until the host sets one (default 250000)\n"
    "  --error-every N        every N-th frame on the bus is destroyed by an error frame "
    "(retried)\n"
    "  --drop-every N         every N-th frame is lost on its way into the adapter\n"
    "  --bus-off K:T0:T1      beacon K is bus-off from T0 to T1 seconds (sends and hears nothing)\n"
    "  --help                 this text\n"
    "\n"
    "Beacons with a blank EEPROM have no node-ID (0xFF) and wait for LSS (fastscan finds them).\n"
    "Exit status: 0 done (duration over, SIGTERM or SIGINT), 2 bad arguments, 1 runtime error.\n";

static volatile sig_atomic_t g_stop;

static void on_signal(int sig) {
    (void)sig;
    g_stop = 1;
}

typedef struct can_sim {
    hb_beacon *b;
    int count;
    rh_can_bus bus;
    rh_slcan slcan;
    rh_pty pty;
    uint64_t now, next_poll, poll_ticks;
    uint64_t serial0;
} can_sim;

static can_sim g_sim;

/* ---- the beacons' CAN port ---- */
static void port_can_send(void *ctx, const rd_can_frame *f) {
    hb_beacon *b = (hb_beacon *)ctx;
    rh_can_send(&g_sim.bus, b->index, f, b->now);
}

static void port_can_config(void *ctx, uint32_t bitrate) {
    hb_beacon *b = (hb_beacon *)ctx;
    g_sim.bus.node[b->index].bitrate = bitrate;
}

static void port_read_serial(void *ctx, uint8_t out[8]) {
    hb_beacon *b = (hb_beacon *)ctx;
    uint64_t s = g_sim.serial0 + (uint64_t)b->index;
    for (int i = 0; i < 8; i++)
        out[i] = (uint8_t)(s >> (56 - 8 * i));
}

static void setup_port(hb_beacon *b) {
    b->port.can_send = port_can_send;
    b->port.can_config = port_can_config;
    b->port.read_serial = port_read_serial;
}

/* ---- the adapter ---- */
static void adapter_reply(void *ctx, const char *text, size_t n) {
    rh_pty_write(&((can_sim *)ctx)->pty, text, n);
}

static void adapter_send(void *ctx, const rd_can_frame *f) {
    can_sim *s = (can_sim *)ctx;
    rh_can_send(&s->bus, s->count, f, s->now);
}

static void adapter_bitrate(void *ctx, uint32_t bitrate) {
    can_sim *s = (can_sim *)ctx;
    s->bus.node[s->count].bitrate = bitrate;
}

static void deliver(void *ctx, int node, const rd_can_frame *f, uint64_t t) {
    can_sim *s = (can_sim *)ctx;
    if (node == s->count) {
        if (s->slcan.open) {
            char text[32];
            rh_pty_write(&s->pty, text, rh_slcan_format(f, text));
        }
        return;
    }
    hb_beacon *b = &s->b[node];
    b->now = t;
    rd_app_can_rx(&b->app, f);
}

/* The adapter takes part in the bus (receives, acknowledges) only while open. */
static void adapter_sync(can_sim *s) {
    s->bus.node[s->count].bitrate = s->slcan.open ? s->slcan.bitrate : 0;
}

static void read_host(can_sim *s) {
    uint8_t buf[512];
    ssize_t n;
    rh_slcan_io io = {s, adapter_reply, adapter_send, adapter_bitrate};
    while ((n = rh_pty_read(&s->pty, buf, sizeof buf)) > 0) {
        rh_slcan_input(&s->slcan, buf, (size_t)n, &io);
        adapter_sync(s);
    }
}

/* Runs every event (bus frames, LED edges, main-loop polls) with tick < `until`. */
static void run_events(can_sim *s, uint64_t until) {
    unsigned spin = 0;
    for (;;) {
        uint64_t t = s->next_poll;
        uint64_t tb = rh_can_next(&s->bus, s->now);
        if (tb < t)
            t = tb;
        for (int i = 0; i < s->count; i++) {
            uint64_t te = hb_next_edge(&s->b[i]);
            if (te < t)
                t = te;
        }
        if (t >= until)
            break;
        s->now = t;
        rh_can_run(&s->bus, t);
        for (int i = 0; i < s->count; i++)
            hb_run_edges(&s->b[i], t);
        if (s->next_poll == t) {
            for (int i = 0; i < s->count; i++)
                hb_poll(&s->b[i], t);
            s->next_poll += s->poll_ticks;
        }
        if ((++spin & 0xFFFu) == 0 && g_stop)
            break;
    }
}

/* FILE for beacon k: {n} -> k, else FILE.k when there are several beacons. */
static char *path_for(const char *path, int k, int count) {
    char buf[4096];
    const char *p = strstr(path, "{n}");
    if (p)
        snprintf(buf, sizeof buf, "%.*s%d%s", (int)(p - path), path, k, p + 3);
    else if (count > 1)
        snprintf(buf, sizeof buf, "%s.%d", path, k);
    else
        snprintf(buf, sizeof buf, "%s", path);
    char *s = strdup(buf);
    if (!s)
        exit(1);
    return s;
}

static uint64_t wall_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static uint32_t parse_count(const char *opt, const char *val, uint64_t lo, uint64_t hi) {
    uint64_t v;
    if (!rh_parse_u64(val, &v) || v < lo || v > hi) {
        char msg[64];
        snprintf(msg, sizeof msg, "%s expects %llu..%llu", opt, (unsigned long long)lo,
                 (unsigned long long)hi);
        rh_usage_error(PROG, msg, val);
    }
    return (uint32_t)v;
}

int can_sim_main(int argc, char **argv) {
    can_sim *s = &g_sim;
    rh_options o;
    rh_options_init(&o);
    int count = 1;
    uint32_t bitrate = 250000, error_every = 0, drop_every = 0;
    int off_node = -1;
    double off_t0 = 0, off_t1 = 0;
    s->serial0 = 0x5244000000000001ull;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *val;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            printf(USAGE, RH_OPTIONS_HELP);
            return 0;
        } else if (!strcmp(a, "--can"))
            continue;
        else if (rh_options_take(&o, PROG, argc, argv, &i))
            continue;
        else if (rh_option_value(PROG, "count", argc, argv, &i, &val))
            count = (int)parse_count("--count", val, 1, MAX_BEACONS);
        else if (rh_option_value(PROG, "serial", argc, argv, &i, &val)) {
            char *end;
            unsigned long long v = strtoull(val, &end, 16);
            if (!*val || *end || strlen(val) > 18)
                rh_usage_error(PROG, "--serial expects up to 16 hex digits", val);
            s->serial0 = v;
        } else if (rh_option_value(PROG, "bitrate", argc, argv, &i, &val)) {
            bitrate = parse_count("--bitrate", val, 10000, 1000000);
            if (rd_co_bit_timing_of(bitrate) == 0xFF)
                rh_usage_error(PROG, "--bitrate expects 125000, 250000 or 500000", val);
        } else if (rh_option_value(PROG, "error-every", argc, argv, &i, &val))
            error_every = parse_count("--error-every", val, 2, 1000000);
        else if (rh_option_value(PROG, "drop-every", argc, argv, &i, &val))
            drop_every = parse_count("--drop-every", val, 2, 1000000);
        else if (rh_option_value(PROG, "bus-off", argc, argv, &i, &val)) {
            int k;
            if (sscanf(val, "%d:%lf:%lf", &k, &off_t0, &off_t1) != 3 || k < 1 || off_t0 < 0 ||
                off_t1 <= off_t0)
                rh_usage_error(PROG, "--bus-off expects K:T0:T1 (beacon K, 0 <= T0 < T1 s)", val);
            off_node = k - 1;
        } else
            rh_usage_error(PROG, "unknown argument", a);
    }
    if (off_node >= count)
        rh_usage_error(PROG, "--bus-off: no such beacon", NULL);
    int realtime = o.realtime || o.uart_pty || o.duration < 0;
    uint32_t tick_hz = RD_REG_CLOCK_HZ;

    hb_beacon *b = (hb_beacon *)calloc((size_t)count, sizeof *b);
    if (!b)
        return 1;
    s->b = b;
    s->count = count;
    rh_can_init(&s->bus, count + 1, tick_hz, deliver, s);
    s->bus.error_every = error_every;
    s->bus.drop_every = drop_every;
    if (off_node >= 0) {
        s->bus.node[off_node].bus_off_from = (uint64_t)llround(off_t0 * tick_hz);
        s->bus.node[off_node].bus_off_until = (uint64_t)llround(off_t1 * tick_hz);
    }
    rh_slcan_init(&s->slcan, bitrate);
    adapter_sync(s);
    if (rh_pty_open(&s->pty, "beacon-sim", 1) != 0)
        return 1;
    for (int i = 0; i < count; i++) {
        b[i].index = i;
        b[i].tick_hz = tick_hz;
        b[i].setup_port = setup_port;
        char *path = o.eeprom ? path_for(o.eeprom, i + 1, count) : NULL;
        if (hb_eeprom_open(&b[i], path) != 0)
            return RH_EXIT_USAGE;
        free(path);
        hb_boot(&b[i], 0);
        if (o.trace) {
            path = path_for(o.trace, i + 1, count);
            if (hb_trace_open(&b[i], path) != 0)
                return RH_EXIT_USAGE;
            free(path);
        }
        hb_run_edges(&b[i], 0);
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    printf("slcan: %s\n", s->pty.slave_name);
    fflush(stdout);

    s->poll_ticks = (uint64_t)tick_hz / 1000000u * POLL_US;
    uint64_t end = o.duration >= 0 ? (uint64_t)llround(o.duration * (double)tick_hz) : UINT64_MAX;
    uint64_t wall0 = wall_ns();
    while (!g_stop && s->now < end) {
        if (!realtime) {
            run_events(s, end);
            s->now = end;
            break;
        }
        uint64_t target = (uint64_t)((double)(wall_ns() - wall0) * (double)tick_hz / 1e9);
        if (target > end)
            target = end;
        run_events(s, target);
        if (target > s->now)
            s->now = target;
        struct pollfd pfd = {s->pty.master_fd, POLLIN, 0};
        int r = poll(&pfd, 1, 1);
        if (r > 0 && (pfd.revents & POLLIN)) {
            uint64_t at = (uint64_t)((double)(wall_ns() - wall0) * (double)tick_hz / 1e9);
            if (at > s->now) {
                run_events(s, at);
                s->now = at;
            }
            read_host(s);
        } else if (r > 0) { /* no host has the pty open */
            struct timespec ts = {0, 2000000};
            nanosleep(&ts, NULL);
        }
    }
    for (int i = 0; i < count; i++)
        hb_close(&b[i], s->now);
    rh_pty_close(&s->pty);
    free(b);
    return 0;
}

int main(int argc, char **argv) {
    return can_sim_main(argc, argv);
}
