/* beacon_sim.c - beacon-sim: the firmware core on the host, one or more beacons on one RS-485 bus.
 *
 * Time is virtual (timer ticks at 16 MHz). Without a pty and without --realtime the simulation
 * runs as fast as it can for --duration seconds; with --uart-pty (or --realtime) the virtual clock
 * follows the wall clock, so a Modbus master (pymodbus, mbpoll) can talk to the pty in real time.
 * Every beacon's main loop is polled every 100 us of virtual time; its LED edges come from the
 * core one at a time per channel as the Timer1 compare interrupt takes them on the AVR.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "beacon_paths.h"
#include "config_store.h"
#include "credentials.h"
#include "crc16.h"
#include "encoder.h"
#include "host_beacon.h"
#include "host_bus.h"
#include "program.h"
#include "registers.h"
#include "serial_number.h"
#include "sim_options.h"

#define PROG "beacon-sim"
#define EXIT_USAGE RH_EXIT_USAGE
#define EXIT_POWERCUT 3
#define POLL_US 100u
#define MAX_SETS 32

static const char USAGE[] = /* printf format: %s is RH_OPTIONS_HELP */
    "usage: beacon-sim [options]\n"
    "Runs the ringdot beacon firmware core natively: LED edges to a trace file, Modbus RTU on a\n"
    "pseudo-terminal, EEPROM in a file.\n"
    "\n"
    "%s"
    "  --count N              N beacons on one bus (1..247). Beacon k (1..N) uses FILE.k for\n"
    "                         --eeprom and --trace unless the name contains {n} (k) or, for the\n"
    "                         trace, {address} (its Modbus address at start). Beacons 2..N with "
    "an\n"
    "                         empty EEPROM get consecutive addresses after beacon 1's (saved or\n"
    "                         factory) address.\n"
    "  --same-address         with --count: beacons with an empty EEPROM all get beacon 1's\n"
    "                         address (a bus with duplicates, for `ringdot beacon recover`)\n"
    "  --serial HEX           serial number of beacon 1 (beacon k: HEX + k - 1), written into an\n"
    "                         EEPROM without one (its last 8 bytes, where the flasher writes it);\n"
    "                         default: derived from the EEPROM file name and k\n"
    "  --powercut-after-writes N\n"
    "                         lose power right after the N-th EEPROM byte write (counted over all\n"
    "                         beacons): the EEPROM file keeps exactly the bytes written, the\n"
    "                         process exits with status 3\n"
    "  --bus-script FILE      bytes the host puts on the bus at given virtual times, one frame "
    "per\n"
    "                         line: 'T_SECONDS HEX HEX ... [crc]' ('crc' appends the Modbus CRC;\n"
    "                         '#' starts a comment). Works without a pty, as fast as possible.\n"
    "  --set KEY=VALUE        factory configuration for an empty EEPROM (repeatable). The config "
    "is\n"
    "                         stored into the empty EEPROM before boot, as a factory-programmed\n"
    "                         beacon would have it. Keys (register names, SPEC §7):\n"
    "                           beacon_id|id, id_bits|bits, coding (off steady rupsook tupsook\n"
    "                           upsook ufsook lookup spb), header (long short), led_keys|keys\n"
    "                           (both ring ring_dot), symbol_period (Q32.16 ticks),\n"
    "                           symbol_period_s (seconds), carrier_n, hf_half_period (ticks),\n"
    "                           fps_nominal (fps, e.g. 29.97), osccal, modbus_address|address,\n"
    "                           baud (Bd, e.g. 19200), parity (none odd even)\n"
    "  --clock-hz HZ          timer tick rate of the simulated beacons (default 16000000, the\n"
    "                         board; register values in ticks keep their meaning in ticks)\n"
    "  --can                  the CAN variant instead: a simulated CAN bus with an SLCAN\n"
    "                         adapter on a pty (options: beacon-sim --can --help)\n"
    "  --help                 this text\n"
    "\n"
    "The simulated bus does not model parity: a host may open the pty 8N1 (pyserial must, as this\n"
    "pty driver drops PARENB and then refuses pyserial's second tcsetattr) and talk to an 8E1 "
    "beacon.\n"
    "\n"
    "Exit status: 0 done (duration over, SIGTERM or SIGINT; traces flushed), 2 bad arguments,\n"
    "3 simulated power cut, 1 runtime error.\n";

static volatile sig_atomic_t g_stop;
static hb_beacon *g_beacons;
static int g_count;
static unsigned long g_powercut_after; /* 0: never */
static unsigned long g_writes;

static void on_signal(int sig) {
    (void)sig;
    g_stop = 1;
}

static void on_eeprom_write(hb_beacon *b, uint16_t addr) {
    (void)addr;
    g_writes++;
    if (g_powercut_after && g_writes == g_powercut_after) {
        /* the trace is the observer's, not the beacon's: keep it */
        for (int i = 0; i < g_count; i++)
            hb_close(&g_beacons[i], b->now);
        fflush(stdout);
        _exit(EXIT_POWERCUT);
    }
}

static void usage_error(const char *msg, const char *arg) {
    rh_usage_error(PROG, msg, arg);
}

static int name_index(const char *const *names, int n, const char *s, uint64_t *out) {
    for (int i = 0; i < n; i++)
        if (strcmp(names[i], s) == 0) {
            *out = (uint64_t)i;
            return 1;
        }
    return rh_parse_u64(s, out);
}

/* Applies one --set KEY=VALUE to *c; exits with status 2 on a bad key or value. */
static void apply_set(rd_config *c, const char *kv, uint32_t tick_hz) {
    static const char *const codings[] = {"off",    "steady", "rupsook", "tupsook",
                                          "upsook", "ufsook", "lookup",  "spb"};
    static const char *const headers[] = {"long", "short"};
    static const char *const keys[] = {"both", "ring", "ring_dot"};
    static const char *const parities[] = {"none", "odd", "even"};
    const char *eq = strchr(kv, '=');
    if (!eq || eq == kv)
        usage_error("--set expects KEY=VALUE", kv);
    char key[64];
    size_t kl = (size_t)(eq - kv);
    if (kl >= sizeof key)
        usage_error("--set: unknown key", kv);
    memcpy(key, kv, kl);
    key[kl] = '\0';
    const char *val = eq + 1;
    uint64_t v = 0;
    double d = 0;
    uint16_t reg;
    int ok;
    if (!strcmp(key, "beacon_id") || !strcmp(key, "id")) {
        reg = RD_HR_BEACON_ID;
        ok = rh_parse_u64(val, &v) && v <= 0xFFFF;
    } else if (!strcmp(key, "id_bits") || !strcmp(key, "bits")) {
        reg = RD_HR_ID_BITS;
        ok = rh_parse_u64(val, &v);
    } else if (!strcmp(key, "coding")) {
        reg = RD_HR_CODING;
        ok = name_index(codings, 8, val, &v);
    } else if (!strcmp(key, "header")) {
        reg = RD_HR_HEADER;
        ok = name_index(headers, 2, val, &v);
    } else if (!strcmp(key, "led_keys") || !strcmp(key, "keys")) {
        reg = RD_HR_LED_KEYS;
        ok = name_index(keys, 3, val, &v);
    } else if (!strcmp(key, "symbol_period") || !strcmp(key, "symbol_period_q16")) {
        reg = RD_HR_SYMBOL_PERIOD;
        ok = rh_parse_u64(val, &v);
    } else if (!strcmp(key, "symbol_period_s")) {
        reg = RD_HR_SYMBOL_PERIOD;
        ok = rh_parse_double(val, &d) && d > 0 && d < 60;
        v = ok ? (uint64_t)llround(d * (double)tick_hz * 65536.0) : 0;
    } else if (!strcmp(key, "carrier_n")) {
        reg = RD_HR_CARRIER_N;
        ok = rh_parse_u64(val, &v);
    } else if (!strcmp(key, "hf_half_period")) {
        reg = RD_HR_HF_HALF_PERIOD;
        ok = rh_parse_u64(val, &v);
    } else if (!strcmp(key, "fps_nominal") || !strcmp(key, "fps")) {
        reg = RD_HR_FPS_NOMINAL;
        ok = rh_parse_double(val, &d) && d > 0 && d < 655.36;
        v = ok ? (uint64_t)llround(d * 100.0) : 0;
    } else if (!strcmp(key, "osccal")) {
        reg = RD_HR_OSCCAL;
        ok = rh_parse_u64(val, &v);
    } else if (!strcmp(key, "modbus_address") || !strcmp(key, "address")) {
        reg = RD_HR_MODBUS_ADDRESS;
        ok = rh_parse_u64(val, &v);
    } else if (!strcmp(key, "baud")) {
        reg = RD_HR_BAUD;
        ok = rh_parse_u64(val, &v);
        if (ok && v >= 9600) /* given in Bd; the register counts 100 Bd */
            v /= 100;
    } else if (!strcmp(key, "parity")) {
        reg = RD_HR_PARITY;
        ok = name_index(parities, 3, val, &v);
    } else {
        usage_error("--set: unknown key", key);
        return;
    }
    if (!ok || !rd_hr_value_ok(reg, v)) {
        fprintf(stderr, "beacon-sim: --set %s: value '%s' out of range for register %s\n", key, val,
                key);
        exit(EXIT_USAGE);
    }
    for (uint16_t a = 0; a < rd_hr_count(reg); a++) /* multi-word values high word first */
        rd_config_set_word(c, (uint16_t)(reg + a),
                           (uint16_t)(v >> (16u * (rd_hr_count(reg) - 1u - a))));
}

/* Nothing stored but (perhaps) the serial number. */
static int eeprom_blank(const hb_beacon *b) {
    for (unsigned i = 0; i < HB_EEPROM_SIZE; i++)
        if (b->eeprom[i] != 0xFF && (i < RD_CRED_SERIAL_EEPROM || i >= RD_CRED_SERIAL_EEPROM + 8u))
            return 0;
    return 1;
}

/* Writes the factory configuration into an empty EEPROM (before boot, not counted as writes);
 * beacon k gets the k-th address from the factory one, or that one itself (`same`). */
static void seed_eeprom(hb_beacon *b, const rd_config *factory, int k, int same) {
    rd_config c = *factory;
    c.modbus_address = (uint8_t)(factory->modbus_address + (same ? 0 : k - 1));
    b->port.ctx = b;
    b->port.eeprom_size = HB_EEPROM_SIZE;
    hb_boot(b, 0); /* sets up the port callbacks; the program is rebuilt after seeding */
    rd_store st;
    rd_config tmp;
    rd_store_load(&st, &b->port, &tmp);
    if (rd_store_save(&st, &c) != 0) {
        fprintf(stderr, "beacon-sim: cannot store the factory config into the EEPROM\n");
        exit(1);
    }
}

static uint64_t wall_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static void sleep_ns(uint64_t ns) {
    struct timespec ts = {(time_t)(ns / 1000000000ull), (long)(ns % 1000000000ull)};
    nanosleep(&ts, NULL);
}

/* One frame of --bus-script. */
typedef struct script_frame {
    uint64_t tick;
    uint16_t len;
    uint8_t data[260];
} script_frame;

/* Reads a --bus-script file; exits with status 2 naming the line on bad input. */
static script_frame *read_script(const char *path, uint32_t tick_hz, int *count) {
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "beacon-sim: %s: cannot open bus script: %s\n", path, strerror(errno));
        exit(EXIT_USAGE);
    }
    script_frame *v = NULL;
    int n = 0, cap = 0;
    char line[2048];
    unsigned lineno = 0;
    uint64_t last = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        char *hash = strchr(line, '#');
        if (hash)
            *hash = '\0';
        char *tok = strtok(line, " \t\r\n");
        if (!tok)
            continue;
        double t;
        if (!rh_parse_double(tok, &t) || t < 0) {
            fprintf(stderr, "beacon-sim: %s:%u: expected a time in seconds, got '%s'\n", path,
                    lineno, tok);
            exit(EXIT_USAGE);
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 16;
            v = (script_frame *)realloc(v, (size_t)cap * sizeof *v);
            if (!v)
                exit(1);
        }
        script_frame *fr = &v[n];
        fr->tick = (uint64_t)llround(t * (double)tick_hz);
        fr->len = 0;
        if (fr->tick < last) {
            fprintf(stderr, "beacon-sim: %s:%u: times must not decrease\n", path, lineno);
            exit(EXIT_USAGE);
        }
        last = fr->tick;
        while ((tok = strtok(NULL, " \t\r\n"))) {
            char *end;
            if (!strcmp(tok, "crc")) {
                uint16_t crc = rd_crc16(fr->data, fr->len);
                if (fr->len + 2u > sizeof fr->data)
                    break;
                fr->data[fr->len++] = (uint8_t)crc;
                fr->data[fr->len++] = (uint8_t)(crc >> 8);
                continue;
            }
            unsigned long b = strtoul(tok, &end, 16);
            if (*end || b > 255 || fr->len >= sizeof fr->data - 2) {
                fprintf(stderr,
                        "beacon-sim: %s:%u: expected hex bytes (00..ff) or 'crc', got '%s'\n", path,
                        lineno, tok);
                exit(EXIT_USAGE);
            }
            fr->data[fr->len++] = (uint8_t)b;
        }
        n++;
    }
    fclose(f);
    *count = n;
    return v;
}

typedef struct sim {
    hb_beacon *b;
    int count;
    hb_bus *bus;
    uint64_t now, next_poll, poll_ticks;
    script_frame *script;
    int script_n, script_i;
} sim;

/* Runs every event (bus bytes, LED edges, main-loop polls) with tick < `until`. */
static void run_events(sim *s, uint64_t until) {
    unsigned spin = 0;
    for (;;) {
        uint64_t t = s->next_poll;
        uint64_t tb = hb_bus_next(s->bus);
        uint64_t ts = s->script_i < s->script_n ? s->script[s->script_i].tick : UINT64_MAX;
        if (tb < t)
            t = tb;
        if (ts < t)
            t = ts;
        for (int i = 0; i < s->count; i++) {
            uint64_t te = hb_next_edge(&s->b[i]);
            if (te < t)
                t = te;
        }
        if (t >= until)
            break;
        s->now = t;
        if (ts == t) {
            script_frame *fr = &s->script[s->script_i++];
            hb_bus_send(s->bus, HB_SRC_HOST, fr->data, fr->len, t,
                        s->count ? hb_char_ticks(&s->b[0]) : 1);
            continue; /* the bytes are delivered as their stop bits end */
        }
        if (tb == t)
            hb_bus_deliver(s->bus, t);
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

/* --can: the CAN variant is its own program beside this one (the core is built for one bus). */
static int run_can_sim(char **argv) {
    char path[4096];
    ssize_t n = readlink("/proc/self/exe", path, sizeof path - 32);
    char *slash = n > 0 ? memchr(path, '/', (size_t)n) : NULL;
    if (!slash) {
        fprintf(stderr, "beacon-sim: --can: cannot find this program's folder\n");
        return 1;
    }
    path[n] = '\0';
    strcpy(strrchr(path, '/') + 1, "beacon-sim-can");
    execv(path, argv);
    fprintf(stderr, "beacon-sim: --can: cannot run %s: %s\n", path, strerror(errno));
    return 1;
}

int main(int argc, char **argv) {
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--can"))
            return run_can_sim(argv);
    const char *script = NULL;
    const char *sets[MAX_SETS];
    int nsets = 0, count = 1, same_address = 0, have_serial = 0;
    uint64_t serial = 0;
    rh_options o;
    rh_options_init(&o);
    uint32_t tick_hz = RD_REG_CLOCK_HZ;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *val;
        uint64_t v;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            printf(USAGE, RH_OPTIONS_HELP);
            return 0;
        } else if (rh_options_take(&o, PROG, argc, argv, &i))
            continue;
        else if (rh_option_value(PROG, "bus-script", argc, argv, &i, &val))
            script = val;
        else if (rh_option_value(PROG, "count", argc, argv, &i, &val)) {
            if (!rh_parse_u64(val, &v) || v < 1 || v > 247)
                usage_error("--count expects 1..247", val);
            count = (int)v;
        } else if (rh_option_value(PROG, "powercut-after-writes", argc, argv, &i, &val)) {
            if (!rh_parse_u64(val, &v) || v < 1)
                usage_error("--powercut-after-writes expects a positive count", val);
            g_powercut_after = (unsigned long)v;
        } else if (rh_option_value(PROG, "clock-hz", argc, argv, &i, &val)) {
            if (!rh_parse_u64(val, &v) || v < 1000000 || v > 100000000 || v % 1000000)
                usage_error("--clock-hz expects a whole number of MHz, 1..100 MHz", val);
            tick_hz = (uint32_t)v;
        } else if (!strcmp(a, "--same-address")) {
            same_address = 1;
        } else if (rh_option_value(PROG, "serial", argc, argv, &i, &val)) {
            if (!rh_serial_parse(val, &serial))
                usage_error("--serial expects up to 16 hex digits", val);
            have_serial = 1;
        } else if (rh_option_value(PROG, "set", argc, argv, &i, &val)) {
            if (nsets == MAX_SETS)
                usage_error("too many --set options", NULL);
            sets[nsets++] = val;
        } else
            usage_error("unknown argument", a);
    }
    const char *trace = o.trace, *eeprom = o.eeprom;
    int want_pty = o.uart_pty, realtime = o.realtime;
    double duration = o.duration;
    if (duration < 0 && !realtime)
        usage_error("give --duration S (or --uart-pty / --realtime to run until SIGTERM)", NULL);

    rd_config factory;
    rd_config_defaults(&factory);
    for (int i = 0; i < nsets; i++)
        apply_set(&factory, sets[i], tick_hz);
    if (nsets) {
        int err = rd_program_check(&factory);
        if (err) {
            fprintf(stderr,
                    "beacon-sim: --set: the configuration cannot be transmitted "
                    "(rd_program_check error %d)\n",
                    err);
            return EXIT_USAGE;
        }
    }
    if (!same_address && (int)factory.modbus_address + count - 1 > 247)
        usage_error("--count: addresses would exceed 247", NULL);

    hb_beacon *b = (hb_beacon *)calloc((size_t)count, sizeof *b);
    hb_bus *bus = (hb_bus *)calloc(1, sizeof *bus);
    if (!b || !bus)
        return 1;
    g_beacons = b;
    g_count = count;
    if (hb_bus_open(bus, b, count, want_pty) != 0)
        return 1;
    for (int i = 0; i < count; i++) {
        b[i].index = i;
        b[i].tick_hz = tick_hz;
        b[i].bus = bus;
        char *path = eeprom ? rh_beacon_path(eeprom, i + 1, count, -1) : NULL;
        if (hb_eeprom_open(&b[i], path) != 0)
            return EXIT_USAGE;
        uint64_t sn = have_serial ? serial + (uint64_t)i : rh_serial_default(path, i);
        if (rh_serial_provision(&b[i].eeprom_file, b[i].eeprom, RD_CRED_SERIAL_EEPROM, sn) < 0)
            return 1;
        free(path);
        if (eeprom_blank(&b[i]) && (nsets || count > 1))
            seed_eeprom(&b[i], &factory, i + 1, same_address);
        else if (i == 0 && count > 1) {
            /* a saved first beacon sets where the consecutive addresses of the others start */
            hb_boot(&b[0], 0);
            factory.modbus_address = b[0].app.live.modbus_address;
            if (!same_address && (int)factory.modbus_address + count - 1 > 247)
                usage_error("--count: addresses would exceed 247", NULL);
        }
    }
    hb_on_eeprom_write = on_eeprom_write; /* from here on writes count towards a power cut */
    for (int i = 0; i < count; i++) {
        hb_boot(&b[i], 0);
        if (trace) {
            char *path = rh_beacon_path(trace, i + 1, count, b[i].app.live.modbus_address);
            if (hb_trace_open(&b[i], path) != 0)
                return EXIT_USAGE;
            free(path);
        }
        hb_run_edges(&b[i], 0); /* the levels at t = 0 are in every trace, even for --duration 0 */
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    if (want_pty)
        rh_pty_announce(&bus->pty);

    sim s = {b, count, bus, 0, 0, (uint64_t)tick_hz / 1000000u * POLL_US, NULL, 0, 0};
    if (script)
        s.script = read_script(script, tick_hz, &s.script_n);
    uint64_t end = duration >= 0 ? (uint64_t)llround(duration * (double)tick_hz) : UINT64_MAX;
    uint64_t wall0 = wall_ns();
    while (!g_stop && s.now < end) {
        if (!realtime) {
            run_events(&s, end);
            if (!g_stop)
                s.now = end;
            break;
        }
        uint64_t elapsed = wall_ns() - wall0;
        uint64_t target = (uint64_t)((double)elapsed * (double)tick_hz / 1e9);
        if (target > end)
            target = end;
        run_events(&s, target);
        if (target > s.now)
            s.now = target;
        if (s.now >= end)
            break;
        /* wait for the host (or 1 ms), then put what it wrote on the wire at the present tick */
        if (bus->pty.master_fd >= 0) {
            struct pollfd pfd = {bus->pty.master_fd, POLLIN, 0};
            int r = poll(&pfd, 1, 1);
            if (r > 0 && (pfd.revents & POLLIN)) {
                uint64_t at = (uint64_t)((double)(wall_ns() - wall0) * (double)tick_hz / 1e9);
                while (hb_bus_read_host(bus, at > s.now ? at : s.now) > 0) {
                }
            } else if (r > 0) /* POLLHUP: no host has the pty open */
                sleep_ns(2000000);
        } else
            sleep_ns(1000000);
    }
    for (int i = 0; i < count; i++)
        hb_close(&b[i], s.now);
    hb_bus_close(bus);
    free(s.script);
    free(bus);
    free(b);
    return 0;
}
