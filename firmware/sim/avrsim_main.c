/* avrsim_main.c - beacon-avrsim: options, set-up and the run loop (see avrsim.h for the files).
 *
 * Command shape shared with beacon-sim (harness/sim_options.h): --uart-pty,
 * --trace FILE, --eeprom FILE, --duration S, --realtime; plus --elf FILE, --bootloader HEX and the
 * options listed by --help. README.md in this directory explains the models behind each option.
 */
#define _GNU_SOURCE
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "sim_elf.h"

#include "avrsim.h"
#include "serial_number.h"

#define HANG_KEY 0xDE /* GPIOR2 value that hangs the main loop of beacon-faults.elf */

avrsim_options opt;
avr_t *avr;
FILE *bus_log;
rh_trace trace;
int debug_ocr;
volatile sig_atomic_t stop_requested;

void avrsim_die(const char *msg, const char *arg) {
    fprintf(stderr, "%s: %s%s%s\n", PROG, msg, arg ? ": " : "", arg ? arg : "");
    exit(RH_EXIT_USAGE);
}

uint64_t avrsim_ns(uint64_t cycle) {
    return rh_ns_of_ticks(cycle, CLOCK_HZ);
}

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

/* simavr's messages go to stderr (stdout carries only the "pty:" line), errors and warnings only.
 */
static void sim_logger(avr_t *a, const int level, const char *format, va_list ap) {
    (void)a;
    if (level == LOG_ERROR || level == LOG_WARNING) {
        fputs(PROG ": simavr: ", stderr);
        vfprintf(stderr, format, ap);
    }
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long) {
    (void)a, (void)how_long;
}

static const char USAGE[] = /* printf format: %s is RH_OPTIONS_HELP */
    "usage: beacon-avrsim [options]\n"
    "Runs the real ATmega328P beacon ELF in simavr: LED edges to a trace file, USART0 on a\n"
    "pseudo-terminal, EEPROM in a file. Without --duration it runs until SIGINT/SIGTERM.\n"
    "\n"
    "%s"
    "  --elf FILE             application ELF (default firmware/build/avr/beacon.elf), or an\n"
    "                         Intel HEX file (*.hex, e.g. the stamped beacon.hex); none: erased\n"
    "                         application flash\n"
    "  --bootloader HEX       load a bootloader (firmware/boot, optiboot) at its address; reset\n"
    "                         vectors to it (BOOTRST)\n"
    "  --flash FILE           the flash in a file: created from --elf/--bootloader when missing "
    "or\n"
    "                         empty, else loaded as the last run left it; self-programmed pages\n"
    "                         are written to it as they change (they survive a kill)\n"
    "  --count N              N beacons on one simulated RS-485 bus behind the one pty (each its\n"
    "                         own process with --rs485; FILE options per beacon: {n} or FILE.k;\n"
    "                         --serial counts up); collisions are reported on stderr\n"
    "  --can                  the CAN board: an MCP2515 model on the SPI, an SLCAN adapter on\n"
    "                         a pty (first line 'slcan: /dev/pts/N'; --elf: beacon-can.elf);\n"
    "                         with --count N: N CAN beacons on one lock-step bus behind that\n"
    "                         adapter (every beacon runs the same 1 ms slices of simulated time)\n"
    "  --rs485                model the transceiver: a byte reaches the bus only while DE is on\n"
    "  --reset-on-open        emulate the DTR auto-reset of an Arduino-style board: after the\n"
    "                         host opens the pty, an external reset precedes its first byte\n"
    "  --bus-log FILE         RS-485 log: 't_ns de L', 't_ns tx 0xBB start_ns end_ns',\n"
    "                         't_ns rx 0xBB', 't_ns reset N', 't_ns hang', 't_ns second N'\n"
    "  --hang-at S            write the hang key to GPIOR2 at S seconds (beacon-faults.elf)\n"
    "  --flash-dump FILE      write the 32 KB flash image on exit\n"
    "  --serial HEX           serial number written into an EEPROM without one (its last 8\n"
    "                         bytes, where the flasher writes it); default: derived from the\n"
    "                         EEPROM file name (simavr does not model the signature row)\n"
    "  --quiet                no summary on stderr\n"
    "  --help                 this text\n"
    "\n"
    "Exit status: 0 done (duration over, SIGTERM or SIGINT; trace finished), 2 bad arguments or\n"
    "input files, 1 the simulated CPU crashed or a runtime error.\n";

static void parse_options(int argc, char **argv) {
    opt.hang_at = -1;
    opt.can_bus_fd = -1;
    rh_options_init(&opt.common);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            printf(USAGE, RH_OPTIONS_HELP);
            exit(0);
        } else if (rh_options_take(&opt.common, PROG, argc, argv, &i))
            continue;
        else if (rh_option_value(PROG, "elf", argc, argv, &i, &v))
            opt.elf = v;
        else if (rh_option_value(PROG, "bootloader", argc, argv, &i, &v))
            opt.bootloader = v;
        else if (rh_option_value(PROG, "flash-dump", argc, argv, &i, &v))
            opt.flash_dump = v;
        else if (rh_option_value(PROG, "flash", argc, argv, &i, &v))
            opt.flash_file = v;
        else if (rh_option_value(PROG, "count", argc, argv, &i, &v)) {
            uint64_t n;
            if (!rh_parse_u64(v, &n) || n < 1 || n > 32)
                rh_usage_error(PROG, "--count expects 1..32 beacons", v);
            opt.count = (int)n;
        } else if (rh_option_value(PROG, "can-bus-fd", argc, argv, &i, &v)) {
            uint64_t n; /* internal: given by the --can --count bus to its beacons */
            if (!rh_parse_u64(v, &n) || n > 1023)
                rh_usage_error(PROG, "--can-bus-fd expects a file descriptor", v);
            opt.can_bus_fd = (int)n;
        } else if (!strcmp(a, "--rs485"))
            opt.rs485 = 1;
        else if (!strcmp(a, "--can"))
            opt.can = 1;
        else if (rh_option_value(PROG, "bus-log", argc, argv, &i, &v))
            opt.bus_log = v;
        else if (rh_option_value(PROG, "hang-at", argc, argv, &i, &v)) {
            if (!rh_parse_double(v, &opt.hang_at) || opt.hang_at < 0)
                rh_usage_error(PROG, "--hang-at expects a number of seconds", v);
        } else if (rh_option_value(PROG, "serial", argc, argv, &i, &v)) {
            if (!rh_serial_parse(v, &opt.serial))
                rh_usage_error(PROG, "--serial expects up to 16 hex digits", v);
            opt.have_serial = 1;
        } else if (!strcmp(a, "--reset-on-open"))
            opt.reset_on_open = 1;
        else if (!strcmp(a, "--quiet"))
            opt.quiet = 1;
        else
            rh_usage_error(PROG, "unknown argument", a);
    }
    if (opt.can) /* the host's CAN timeouts are wall-clock; on a lock-step bus the bus paces */
        opt.common.realtime = opt.can_bus_fd < 0;
    if (!opt.elf)
        opt.elf = opt.can ? BEACON_CAN_DEFAULT_ELF : BEACON_DEFAULT_ELF;
}

/* Writes `len` bytes to PATH through a temporary file (never a half image under PATH). */
static void write_atomic(const char *path, const void *data, size_t len) {
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp%d", path, (int)getpid());
    FILE *f = fopen(tmp, "wb");
    if (!f || fwrite(data, 1, len, f) != len || fclose(f) != 0) {
        fprintf(stderr, "%s: cannot write %s\n", PROG, path);
        return;
    }
    if (rename(tmp, path) != 0)
        fprintf(stderr, "%s: cannot rename %s to %s\n", PROG, tmp, path);
}

static int is_hex(const char *path) {
    size_t n = strlen(path);
    return n > 4 && !strcmp(path + n - 4, ".hex");
}

static void load_program(void) {
    if (is_hex(opt.elf)) {
        if (hex_load_into_flash(opt.elf) != 0)
            avrsim_die("an application hex must start at address 0", opt.elf);
    } else if (strcmp(opt.elf, "none") != 0) {
        if (access(opt.elf, R_OK) != 0)
            avrsim_die("cannot read the ELF file", opt.elf);
        static elf_firmware_t fw;
        memset(&fw, 0, sizeof fw);
        if (elf_read_firmware(opt.elf, &fw) != 0)
            avrsim_die("not a loadable AVR ELF file", opt.elf);
        fw.frequency = CLOCK_HZ;
        avr_load_firmware(avr, &fw);
    }
    avr->codeend = avr->flashend;
    if (opt.bootloader) {
        uint32_t base = hex_load_into_flash(opt.bootloader);
        if (base < 0x7000u)
            avrsim_die("bootloader does not start in the boot section (>= 0x7000)", opt.bootloader);
        avr->reset_pc = base; /* BOOTRST fuse programmed */
        avr->pc = base;
    }
}

/* A timer at each slice end: a sleeping core (the CAN build idles between interrupts) skips to
 * its next timer event, and the slice's pty and file service must not wait for a later one. */
static avr_cycle_count_t on_slice_end(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)a, (void)when, (void)param;
    return 0;
}

/* Sleeps while the simulation is more than 0.2 ms ahead of the wall clock. */
static void pace(const struct timespec *wall0) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    int64_t wall_ns = (now.tv_sec - wall0->tv_sec) * 1000000000LL + (now.tv_nsec - wall0->tv_nsec);
    int64_t ahead = (int64_t)avrsim_ns(avr->cycle) - wall_ns;
    if (ahead > 200000) {
        struct timespec d = {ahead / 1000000000LL, ahead % 1000000000LL};
        nanosleep(&d, NULL);
    }
}

int main(int argc, char **argv) {
    parse_options(argc, argv);
    if (opt.count > 1)
        return opt.can ? can_bus_run(argc, argv, opt.count) : bus_run(argc, argv, opt.count);
    /* output files first: a bad destination fails before anything runs */
    if (opt.common.trace && rh_trace_open(&trace, PROG, opt.common.trace, CLOCK_HZ) != 0)
        return RH_EXIT_USAGE;
    if (opt.bus_log) {
        bus_log = fopen(opt.bus_log, "w");
        if (!bus_log)
            avrsim_die("cannot write the bus log", opt.bus_log);
        setvbuf(bus_log, NULL, _IOLBF, 0); /* readable while the simulation runs */
    }

    avr_global_logger_set(sim_logger);
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        avrsim_die("simavr has no atmega328p core", NULL);
    avr_init(avr);
    avr->frequency = CLOCK_HZ;
    avr->log = LOG_ERROR;
    avr->sleep = no_sleep;
    load_program();
    eeprom_load(); /* also without --eeprom: the serial number lives there */
    flash_file_load();

    debug_ocr = getenv("AVRSIM_DEBUG_OCR") != NULL;
    pins_attach();
    hooks_attach();
    if (opt.can)
        can_attach();
    else
        uart_attach();

    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    double duration = opt.common.duration;
    uint64_t limit = duration >= 0 ? (uint64_t)(duration * CLOCK_HZ) : UINT64_MAX;
    uint64_t hang_cycle = opt.hang_at >= 0 ? (uint64_t)(opt.hang_at * CLOCK_HZ) : UINT64_MAX;
    struct timespec wall0;
    clock_gettime(CLOCK_MONOTONIC, &wall0);
    int crashed = 0;
    uint64_t next_second = CLOCK_HZ;
    while (!stop_requested && avr->cycle < limit) {
        uint64_t slice_end = avr->cycle + SLICE_CYCLES;
        if (opt.can_bus_fd >= 0) { /* a lock-step bus: run to the granted cycle */
            slice_end = can_link_grant(&stop_requested);
            if (!slice_end)
                break;
            if (slice_end <= avr->cycle) {
                can_service(); /* already there (the last instruction ran past it) */
                continue;
            }
        }
        if (slice_end > limit)
            slice_end = limit;
        avr_cycle_timer_register(avr, slice_end - avr->cycle, on_slice_end, NULL);
        while (avr->cycle < slice_end) {
            int st = avr_run(avr);
            if (st == cpu_Done || st == cpu_Crashed) {
                crashed = 1;
                break;
            }
            if (opt.can)
                can_inject_rx();
            else
                uart_inject_rx();
        }
        if (crashed)
            break;
        if (avr->cycle >= hang_cycle) {
            avr->data[A_GPIOR2] = HANG_KEY;
            hang_cycle = UINT64_MAX;
            if (bus_log)
                fprintf(bus_log, "%llu hang\n", (unsigned long long)avrsim_ns(avr->cycle));
        }
        if (bus_log && avr->cycle >= next_second) { /* heartbeat: simulated time for live readers */
            fprintf(bus_log, "%llu second %llu\n", (unsigned long long)avrsim_ns(avr->cycle),
                    (unsigned long long)(avr->cycle / CLOCK_HZ));
            next_second += CLOCK_HZ;
        }
        if (opt.can)
            can_service();
        else
            uart_service();
        pins_stream(avr->cycle);
        if (eeprom_dirty && opt.common.eeprom)
            eeprom_store();
        flash_file_store();
        if (opt.common.realtime)
            pace(&wall0);
    }
    if (opt.common.eeprom)
        eeprom_store();
    flash_file_store();
    pins_finish();
    if (opt.can)
        can_finish();
    int rc = rh_trace_close(&trace) == 0 ? 0 : 1;
    if (opt.flash_dump)
        write_atomic(opt.flash_dump, avr->flash, avr->flashend + 1u);
    if (bus_log)
        fclose(bus_log);
    if (!opt.quiet)
        fprintf(stderr, "%s: %.6f s simulated, %u resets%s\n", PROG, (double)avr->cycle / CLOCK_HZ,
                hooks_resets, crashed ? ", CPU crashed" : "");
    return crashed ? 1 : rc;
}
