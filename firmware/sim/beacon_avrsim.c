/* beacon_avrsim.c - runs the real ATmega328P beacon ELF (and optionally optiboot) in simavr.
 *
 * Command shape shared with beacon-sim (DESIGN.md): --uart-pty, --trace FILE, --eeprom FILE,
 * --duration S, --realtime; plus --elf FILE, --bootloader HEX and the harness options listed by
 * --help. See README.md in this directory for the models behind each option.
 *
 * Edge trace: the LED outputs are modelled as the ATmega328P does it: while a channel's compare
 * output mode (COM1x in TCCR1A) is non-zero the pin shows the output-compare latch, otherwise the
 * PORTB bit. simavr reports compare matches when its cycle timer runs, which can be a few cycles
 * after the match when a multi-cycle instruction is executing; the harness therefore dates each
 * compare-made edge from the compare register and the instant Timer1 was started (the counter
 * is free-running at clk/1 and never written), which is exactly the match cycle. Trace ticks are
 * CPU cycles since the first start of Timer1 (program tick 0), minus one for compare edges: the
 * counter value at the match, as the firmware computes it.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_eeprom.h"
#include "avr_ioport.h"
#include "avr_timer.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

#include "board.h"
#include "edge_arm.h" /* RD_AVR_START_LEAD */

/* ATmega328P data-space addresses (datasheet register summary). */
enum {
    A_PORTB = 0x25,
    A_DDRB = 0x24,
    A_EECR = 0x3F,
    A_GPIOR2 = 0x4B,
    A_MCUSR = 0x54,
    A_TCCR1A = 0x80,
    A_TCCR1B = 0x81,
    A_TCCR1C = 0x82,
    A_TCNT1L = 0x84,
    A_TCNT1H = 0x85,
    A_OCR1AL = 0x88,
    A_OCR1AH = 0x89,
    A_OCR1BL = 0x8A,
    A_OCR1BH = 0x8B,
    A_UCSR0A = 0xC0,
    A_UCSR0C = 0xC2,
    A_UBRR0L = 0xC4,
    A_UBRR0H = 0xC5,
};
#define EXTRF_BIT 1
#define HANG_KEY 0xDE /* GPIOR2 value that hangs the main loop of beacon-faults.elf */
#define CLOCK_HZ RD_BOARD_CLOCK_HZ
#define SLICE_CYCLES 16000u /* 1 ms of simulated time between host-side services */
#define EEPROM_BYTES RD_BOARD_EEPROM_BYTES

/* ------------------------------------------------------------------ options */

static struct {
    const char *elf, *trace, *eeprom, *bootloader, *flash_dump, *bus_log;
    double duration, hang_at;
    int realtime, uart_pty, reset_on_open, quiet;
} opt = {.elf = NULL, .duration = -1, .hang_at = -1};

static volatile sig_atomic_t stop_requested;
static avr_t *avr;

static void die(const char *msg, const char *arg) {
    fprintf(stderr, "beacon-avrsim: error: %s%s%s\n", msg, arg ? ": " : "", arg ? arg : "");
    exit(2);
}

/* ------------------------------------------------------------------ growable arrays */

typedef struct edge_event {
    int64_t tick;
    uint8_t ch, level;
} edge_event;

static edge_event *events;
static size_t n_events, cap_events;

static void push_event(int64_t tick, uint8_t ch, uint8_t level) {
    if (n_events == cap_events) {
        cap_events = cap_events ? 2 * cap_events : 4096;
        events = realloc(events, cap_events * sizeof *events);
        if (!events)
            die("out of memory", NULL);
    }
    events[n_events++] = (edge_event){tick, ch, level};
}

static FILE *bus_log;

static int64_t ns_of_cycles(uint64_t c) {
    return (int64_t)((c * 1000000000ull + CLOCK_HZ / 2) / CLOCK_HZ);
}

/* ------------------------------------------------------------------ LED output model */

static const uint8_t pin_bit[2] = {RD_PIN_RING_BIT, RD_PIN_DOT_BIT};
static const uint8_t com_shift[2] = {6, 4};
static uint8_t latch[2], shown[2];
static int timer_running, program_started;
static uint64_t timer_start_cycle, program_start_cycle;
static unsigned resets, timer_starts;
static int debug_ocr;              /* AVRSIM_DEBUG_OCR=1: print compare events and arming latency */
static uint64_t dbg_last_match[2]; /* AVRSIM_DEBUG_OCR: interrupt latency probe */

static uint8_t com_mode(uint8_t ch) {
    return (avr->data[A_TCCR1A] >> com_shift[ch]) & 3u;
}

static uint8_t output_level(uint8_t ch) {
    if (com_mode(ch))
        return latch[ch];
    uint8_t m = (uint8_t)(1u << pin_bit[ch]);
    return (avr->data[A_DDRB] & m) && (avr->data[A_PORTB] & m) ? 1 : 0;
}

/* Re-evaluate a channel's pin; an edge at CPU cycle `cycle` if it changed. */
static void update_pin(uint8_t ch, uint64_t cycle) {
    uint8_t lv = output_level(ch);
    if (lv == shown[ch])
        return;
    shown[ch] = lv;
    if (program_started)
        push_event((int64_t)(cycle - program_start_cycle), ch, lv);
}

/* Cycles since the compare match of channel `ch` that simavr reports now (see the file comment):
 * the match happened when the counter passed OCR1x, i.e. (cycle - start) = OCR1x + 1 mod 2^16. */
static uint16_t match_phase(uint8_t ch) {
    uint16_t ocr = ch == 0 ? (uint16_t)(avr->data[A_OCR1AL] | avr->data[A_OCR1AH] << 8)
                           : (uint16_t)(avr->data[A_OCR1BL] | avr->data[A_OCR1BH] << 8);
    uint64_t elapsed = avr->cycle - timer_start_cycle;
    return (uint16_t)((elapsed - ((uint32_t)ocr + 1u)) & 0xFFFFu);
}

/* simavr 1.6 also raises the compare output at every overflow and on every OCR write, with the
 * inverse of the compare action (a PWM rule it applies in normal mode too, where the ATmega328P
 * leaves the pin alone). A compare is a raise carrying the compare action within a few cycles
 * after a true match of the current OCR1x value. */
#define MATCH_SLACK 64u
unsigned long spurious_compares, missed_compares;
static uint64_t last_match[2];

static void on_compare(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    uint8_t ch = (uint8_t)(uintptr_t)param;
    if (!timer_running)
        return;
    uint16_t phase = match_phase(ch);
    uint64_t match = avr->cycle - phase;
    if (debug_ocr)
        fprintf(stderr, "comp ch=%u v=%u el=%llu phase=%u\n", ch, value,
                (unsigned long long)(avr->cycle - timer_start_cycle), phase);
    /* The spurious raises carry the inverse of the compare action (set-on-match raises 0), and
     * one can fall on the very cycle of a true match; a true compare carries the action. */
    uint8_t mode = com_mode(ch);
    int action_ok = (mode == 3 && (value & 1u)) || (mode == 2 && !(value & 1u)) || mode == 1;
    if (phase > MATCH_SLACK || !action_ok || (mode == 1 && match == last_match[ch])) {
        spurious_compares++;
        return;
    }
    last_match[ch] = match;
    latch[ch] = value & 1u;
    dbg_last_match[ch] = avr->cycle - phase;
    update_pin(ch, avr->cycle - phase - 1u); /* minus one: the counter value at the match */
}

/* simavr 1.6 re-arms the compares of a new counter period in its overflow callback and skips a
 * compare whose match lies in the cycles by which that callback ran late (it runs after the
 * instruction in progress): an OCR1x of 0..3 can be missed for a whole period. A watcher a few
 * cycles after every overflow makes such a missed compare as the hardware would: latch, edge
 * (dated exactly) and interrupt flag. */
#define OVF_WATCH_DELAY 12u

static avr_int_vector_t *compare_vector[2];

static avr_int_vector_t *find_vector(uint8_t number) {
    for (int i = 0; i < avr->interrupts.vector_count; i++)
        if (avr->interrupts.vector[i] && avr->interrupts.vector[i]->vector == number)
            return avr->interrupts.vector[i];
    return NULL;
}

static avr_cycle_count_t overflow_watch(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)param;
    if (!timer_running)
        return 0;
    uint64_t period_start = when - OVF_WATCH_DELAY; /* the counter read 0 at this cycle */
    for (uint8_t ch = 0; ch < 2; ch++) {
        uint16_t ocr = ch == 0 ? (uint16_t)(a->data[A_OCR1AL] | a->data[A_OCR1AH] << 8)
                               : (uint16_t)(a->data[A_OCR1BL] | a->data[A_OCR1BH] << 8);
        uint64_t match = period_start + ocr + 1u;
        if (ocr >= OVF_WATCH_DELAY - 1u || match == last_match[ch])
            continue;
        uint8_t mode = com_mode(ch);
        last_match[ch] = match;
        missed_compares++;
        if (mode == 2)
            latch[ch] = 0;
        else if (mode == 3)
            latch[ch] = 1;
        else if (mode == 1)
            latch[ch] ^= 1u;
        update_pin(ch, match - 1u);
        if (compare_vector[ch])
            avr_raise_interrupt(a, compare_vector[ch]);
    }
    return when + 65536u;
}

static void start_overflow_watch(avr_t *a) {
    avr_cycle_timer_cancel(a, overflow_watch, NULL);
    avr_cycle_timer_register(a, 65536u + OVF_WATCH_DELAY, overflow_watch, NULL);
}

static void on_portb(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)value, (void)param;
    update_pin(0, avr->cycle);
    update_pin(1, avr->cycle);
}

/* ------------------------------------------------------------------ register write hooks */

typedef struct wrapped {
    avr_io_write_t c;
    void *param;
} wrapped;

static wrapped w_tccr1a, w_tccr1b, w_eecr;
static int eeprom_dirty;

static void call_orig(avr_t *a, avr_io_addr_t addr, uint8_t v, wrapped *w) {
    if (w->c)
        w->c(a, addr, v, w->param);
    else
        a->data[addr] = v;
}

static void wrap_write(uint16_t addr, avr_io_write_t mine, wrapped *save) {
    int io = AVR_DATA_TO_IO(addr);
    save->c = avr->io[io].w.c;
    save->param = avr->io[io].w.param;
    avr->io[io].w.c = mine;
    avr->io[io].w.param = save;
}

static void hook_tccr1a(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    call_orig(a, addr, v, param);
    update_pin(0, a->cycle);
    update_pin(1, a->cycle);
}

static void hook_tccr1b(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    int was = (a->data[A_TCCR1B] & 7u) != 0;
    call_orig(a, addr, v, param);
    int now = (a->data[A_TCCR1B] & 7u) != 0;
    if (!was && now) {
        timer_running = 1;
        timer_start_cycle = a->cycle;
        timer_starts++;
        start_overflow_watch(a);
        if (!program_started) {
            program_started = 1;
            program_start_cycle = a->cycle + RD_AVR_START_LEAD; /* program tick 0 */
            for (uint8_t ch = 0; ch < 2; ch++)
                push_event(0, ch, shown[ch]); /* levels at program tick 0 */
        }
    } else if (was && !now) {
        timer_running = 0;
    }
}

/* FOC1A/FOC1B (force output compare): applies the compare mode to the latch without a match.
 * simavr 1.6 does not model it; the hardware does. */
static void hook_tccr1c(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)param;
    a->data[addr] = v & 0x3Fu; /* FOC bits read as zero */
    if (debug_ocr)
        fprintf(stderr, "foc v=%02x el=%llu\n", v,
                (unsigned long long)(a->cycle - timer_start_cycle));
    for (uint8_t ch = 0; ch < 2; ch++) {
        if (!(v & (0x80u >> ch)))
            continue;
        switch (com_mode(ch)) {
        case 1:
            latch[ch] ^= 1u;
            break;
        case 2:
            latch[ch] = 0;
            break;
        case 3:
            latch[ch] = 1;
            break;
        default:
            break;
        }
        update_pin(ch, a->cycle);
    }
}

static wrapped w_ocr1al, w_ocr1bl;
static void hook_ocr_dbg(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    call_orig(a, addr, v, param);
    int ch = addr == A_OCR1BL;
    fprintf(stderr, "ocr ch=%d at +%llu after match\n", ch,
            (unsigned long long)(a->cycle - dbg_last_match[ch]));
}

static void hook_eecr(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    call_orig(a, addr, v, param);
    if (v & 0x02u) /* EEPE */
        eeprom_dirty = 1;
}

/* Configuration notes from the firmware (port/avr/simnote.h). */
static char note_buf[512], note_last[512];
static size_t note_len;
static unsigned notes;

static void hook_gpior2(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)param;
    a->data[addr] = v;
    if (v == '\n') {
        note_buf[note_len] = 0;
        memcpy(note_last, note_buf, note_len + 1);
        note_len = 0;
        notes++;
    } else if (note_len + 1 < sizeof note_buf) {
        note_buf[note_len++] = (char)v;
    }
}

/* ------------------------------------------------------------------ reset */

static void (*core_reset)(avr_t *);
static int next_reset_external;

static void on_reset(avr_t *a) {
    if (core_reset)
        core_reset(a);
    timer_running = 0;
    latch[0] = latch[1] = 0;
    resets++;
    if (next_reset_external) {
        a->data[A_MCUSR] |= 1u << EXTRF_BIT;
        next_reset_external = 0;
    }
    /* all pins are inputs now: the gate pull-downs switch the LEDs off */
    update_pin(0, a->cycle);
    update_pin(1, a->cycle);
    if (bus_log)
        fprintf(bus_log, "%lld reset %u\n", (long long)ns_of_cycles(a->cycle), resets);
}

/* ------------------------------------------------------------------ UART <-> pty */

static int pty_fd = -1;
static int pty_hup = 1;
static char pty_name[256];
static struct termios pty_fresh;
static uint8_t rxq[65536];
static size_t rxq_head, rxq_tail; /* bytes from the host, waiting for the wire */
static uint64_t rx_next_cycle;    /* when the next start bit may begin */

typedef struct txbyte {
    uint64_t done;
    uint8_t b;
} txbyte;
static txbyte txq[4096];
static size_t txq_head, txq_tail;
static uint64_t tx_wire_free;

/* One character on the wire, in CPU cycles, from the USART0 configuration. */
static uint64_t frame_cycles(void) {
    uint8_t c = avr->data[A_UCSR0C];
    unsigned ubrr = (unsigned)(avr->data[A_UBRR0L] | (avr->data[A_UBRR0H] & 0x0Fu) << 8);
    unsigned bit = (ubrr + 1u) * ((avr->data[A_UCSR0A] & 0x02u) ? 8u : 16u);
    unsigned data_bits = 5u + ((c >> 1) & 3u);
    unsigned parity = (c & 0x20u) ? 1u : 0u;
    unsigned stop = (c & 0x08u) ? 2u : 1u;
    return (uint64_t)bit * (1u + data_bits + parity + stop);
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    uint64_t start = avr->cycle > tx_wire_free ? avr->cycle : tx_wire_free;
    uint64_t done = start + frame_cycles();
    tx_wire_free = done;
    if (bus_log)
        fprintf(bus_log, "%lld tx 0x%02x %lld %lld\n", (long long)ns_of_cycles(avr->cycle),
                value & 0xFFu, (long long)ns_of_cycles(start), (long long)ns_of_cycles(done));
    size_t next = (txq_tail + 1) % (sizeof txq / sizeof txq[0]);
    if (next != txq_head) {
        txq[txq_tail] = (txbyte){done, (uint8_t)value};
        txq_tail = next;
    }
}

static void on_de(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    static int last = -1;
    int v = (int)(value & 1u);
    if (bus_log && v != last)
        fprintf(bus_log, "%lld de %d\n", (long long)ns_of_cycles(avr->cycle), v);
    last = v;
}

static avr_irq_t *uart_in;

static int reset_pending; /* --reset-on-open: the host opened the port, reset at its first byte */
static void reset_mcu_external(void);

static void inject_rx(void) {
    if (rxq_head == rxq_tail || avr->cycle < rx_next_cycle)
        return;
    if (reset_pending) {
        reset_pending = 0;
        reset_mcu_external();
        rx_next_cycle = avr->cycle + CLOCK_HZ / 1000u; /* the bootloader sets up its UART */
        return;
    }
    uint8_t b = rxq[rxq_head];
    rxq_head = (rxq_head + 1) % sizeof rxq;
    if (bus_log)
        fprintf(bus_log, "%lld rx 0x%02x\n", (long long)ns_of_cycles(avr->cycle), b);
    avr_raise_irq(uart_in, b);
    rx_next_cycle = avr->cycle + frame_cycles();
}

static void open_pty(void) {
    pty_fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (pty_fd < 0 || grantpt(pty_fd) || unlockpt(pty_fd))
        die("cannot create a pty", strerror(errno));
    const char *name = ptsname(pty_fd);
    snprintf(pty_name, sizeof pty_name, "%s", name);
    int s = open(name, O_RDWR | O_NOCTTY);
    if (s < 0 || tcgetattr(s, &pty_fresh) != 0)
        die("cannot open the pty slave", name);
    close(s);
    fcntl(pty_fd, F_SETFL, fcntl(pty_fd, F_GETFL) | O_NONBLOCK);
    printf("pty: %s\n", name);
    fflush(stdout);
}

/* While no client has the port open, keeps the slave's line settings at those of a new pty. This
 * kernel's pty refuses a tcsetattr() whose only change is a bit it does not implement (PARENB:
 * 8E1, the Modbus default), so a client reopening with its previous settings would fail; from the
 * fresh settings its tcsetattr() changes the line discipline flags too and succeeds. Termios
 * requests on the master act on the slave, so this does not open the slave. */
static void restore_pty_settings(void) {
    struct termios t;
    if (tcgetattr(pty_fd, &t) != 0)
        return;
    if (t.c_iflag != pty_fresh.c_iflag || t.c_oflag != pty_fresh.c_oflag ||
        t.c_cflag != pty_fresh.c_cflag || t.c_lflag != pty_fresh.c_lflag)
        tcsetattr(pty_fd, TCSANOW, &pty_fresh);
}

static void reset_mcu_external(void) {
    next_reset_external = 1;
    avr_reset(avr);
}

static void service_pty(void) {
    if (pty_fd < 0)
        return;
    struct pollfd p = {.fd = pty_fd, .events = POLLIN};
    int hup = 0;
    if (poll(&p, 1, 0) > 0 && (p.revents & POLLHUP))
        hup = 1;
    if (pty_hup && !hup && opt.reset_on_open) /* host opened the port: DTR auto-reset */
        reset_pending = 1;
    if (hup)
        reset_pending = 0;
    if (hup)
        restore_pty_settings();
    pty_hup = hup;
    if (!hup) {
        uint8_t buf[512];
        for (;;) {
            size_t room = (rxq_head + sizeof rxq - rxq_tail - 1) % sizeof rxq;
            if (room == 0)
                break;
            ssize_t n = read(pty_fd, buf, room < sizeof buf ? room : sizeof buf);
            if (n <= 0)
                break;
            for (ssize_t i = 0; i < n; i++) {
                rxq[rxq_tail] = buf[i];
                rxq_tail = (rxq_tail + 1) % sizeof rxq;
            }
        }
    }
    while (txq_head != txq_tail && txq[txq_head].done <= avr->cycle) {
        if (!hup) {
            ssize_t n = write(pty_fd, &txq[txq_head].b, 1);
            if (n < 0 && errno == EAGAIN)
                break;
        }
        txq_head = (txq_head + 1) % (sizeof txq / sizeof txq[0]);
    }
}

/* ------------------------------------------------------------------ files */

static void write_atomic(const char *path, const void *data, size_t len) {
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp%d", path, (int)getpid());
    FILE *f = fopen(tmp, "wb");
    if (!f || fwrite(data, 1, len, f) != len || fclose(f) != 0) {
        fprintf(stderr, "beacon-avrsim: error: cannot write %s: %s\n", path, strerror(errno));
        return;
    }
    if (rename(tmp, path) != 0)
        fprintf(stderr, "beacon-avrsim: error: cannot rename %s: %s\n", tmp, strerror(errno));
}

static void save_eeprom(void) {
    if (!opt.eeprom)
        return;
    uint8_t buf[EEPROM_BYTES];
    avr_eeprom_desc_t d = {.ee = buf, .offset = 0, .size = EEPROM_BYTES};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &d);
    write_atomic(opt.eeprom, buf, sizeof buf);
    eeprom_dirty = 0;
}

static void load_eeprom(void) {
    FILE *f = fopen(opt.eeprom, "rb");
    if (!f) {
        if (errno == ENOENT)
            return; /* erased EEPROM; created on exit */
        die("cannot read the EEPROM file", opt.eeprom);
    }
    uint8_t buf[EEPROM_BYTES + 1];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (n != EEPROM_BYTES) {
        char msg[128];
        snprintf(msg, sizeof msg, "EEPROM file must hold exactly %u bytes, has %zu",
                 (unsigned)EEPROM_BYTES, n);
        die(msg, opt.eeprom);
    }
    avr_eeprom_desc_t d = {.ee = buf, .offset = 0, .size = EEPROM_BYTES};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &d);
}

static int cmp_event(const void *a, const void *b) {
    const edge_event *x = a, *y = b;
    if (x->tick != y->tick)
        return x->tick < y->tick ? -1 : 1;
    return 0;
}

static void write_trace(void) {
    if (!opt.trace)
        return;
    /* events are nearly sorted; a stable merge keeps per-channel order */
    for (size_t i = 1; i < n_events; i++) {
        edge_event e = events[i];
        size_t j = i;
        while (j > 0 && cmp_event(&events[j - 1], &e) > 0) {
            events[j] = events[j - 1];
            j--;
        }
        events[j] = e;
    }
    size_t cap = 1024 + n_events * 32;
    char *out = malloc(cap);
    if (!out)
        die("out of memory", NULL);
    size_t len = 0;
    len += (size_t)snprintf(out + len, cap - len, "# source=beacon-avrsim clock_hz=%lu\n",
                            (unsigned long)CLOCK_HZ);
    /* the newest configuration note: key=value pairs, one header line each */
    char note[sizeof note_last];
    memcpy(note, note_last, sizeof note);
    for (char *tok = strtok(note, " "); tok; tok = strtok(NULL, " "))
        if (strchr(tok, '='))
            len += (size_t)snprintf(out + len, cap - len, "# %s\n", tok);
    len += (size_t)snprintf(out + len, cap - len,
                            "# resets=%u timer_starts=%u notes=%u simavr_missed_compares=%lu\n",
                            resets, timer_starts, notes, missed_compares);
    /* simulated time (since power-on, the time base of --bus-log) of program tick 0 */
    len += (size_t)snprintf(out + len, cap - len, "# program_start_ns=%lld\n",
                            (long long)ns_of_cycles(program_start_cycle));
    uint8_t lv[2] = {0, 0};
    if (n_events == 0) /* the application never started: both LEDs stayed off */
        len += (size_t)snprintf(out + len, cap - len, "0 0 0\n");
    for (size_t i = 0; i < n_events;) {
        int64_t t = events[i].tick;
        while (i < n_events && events[i].tick == t) {
            lv[events[i].ch] = events[i].level;
            i++;
        }
        /* t_ns = floor(tick * 1e9 / clock_hz + 1/2) (SPEC §5) */
        long long tns =
            (long long)((t * 2000000000LL + (int64_t)CLOCK_HZ) / (2 * (int64_t)CLOCK_HZ));
        len += (size_t)snprintf(out + len, cap - len, "%lld %u %u\n", tns, lv[0], lv[1]);
    }
    write_atomic(opt.trace, out, len);
    free(out);
}

/* ------------------------------------------------------------------ Intel HEX */

static int hexval(const char *p, int n, unsigned *out) {
    unsigned v = 0;
    for (int i = 0; i < n; i++) {
        char c = p[i];
        v <<= 4;
        if (c >= '0' && c <= '9')
            v |= (unsigned)(c - '0');
        else if (c >= 'A' && c <= 'F')
            v |= (unsigned)(c - 'A' + 10);
        else if (c >= 'a' && c <= 'f')
            v |= (unsigned)(c - 'a' + 10);
        else
            return -1;
    }
    *out = v;
    return 0;
}

/* Loads an Intel HEX file into flash; returns the lowest address written. Record types 00-05
 * (simavr 1.6's reader stops at type 03, which optiboot's hex contains). */
static uint32_t load_hex_into_flash(const char *path) {
    FILE *f = fopen(path, "r");
    if (!f)
        die("cannot read the hex file", path);
    char line[600];
    uint32_t base = 0, lowest = UINT32_MAX;
    unsigned lineno = 0;
    int eof = 0;
    while (!eof && fgets(line, sizeof line, f)) {
        lineno++;
        size_t n = strcspn(line, "\r\n");
        line[n] = 0;
        if (n == 0)
            continue;
        unsigned count, addr, type, sum = 0, v;
        if (line[0] != ':' || n < 11 || hexval(line + 1, 2, &count) || hexval(line + 3, 4, &addr) ||
            hexval(line + 7, 2, &type) || n != 11 + 2 * count) {
            fclose(f);
            die("malformed Intel HEX record", path);
        }
        for (size_t i = 1; i + 1 < n; i += 2) {
            if (hexval(line + i, 2, &v)) {
                fclose(f);
                die("malformed Intel HEX record", path);
            }
            sum += v;
        }
        if ((sum & 0xFFu) != 0) {
            fclose(f);
            die("Intel HEX checksum error", path);
        }
        if (type == 0) {
            for (unsigned i = 0; i < count; i++) {
                uint32_t a = base + addr + i;
                hexval(line + 9 + 2 * i, 2, &v);
                if (a > avr->flashend) {
                    fclose(f);
                    fprintf(stderr,
                            "beacon-avrsim: error: %s:%u: data at 0x%05x lies past the end of the "
                            "32 KB flash (this bootloader does not fit the boot section)\n",
                            path, lineno, (unsigned)a);
                    exit(2);
                }
                avr->flash[a] = (uint8_t)v;
                if (a < lowest)
                    lowest = a;
            }
        } else if (type == 1) {
            eof = 1;
        } else if (type == 2 || type == 4) {
            hexval(line + 9, 4, &v);
            base = type == 2 ? v << 4 : v << 16;
        }
    }
    fclose(f);
    if (lowest == UINT32_MAX)
        die("hex file holds no data", path);
    return lowest;
}

/* ------------------------------------------------------------------ main */

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

/* simavr's messages go to stderr (stdout carries only the "pty:" line), errors and warnings only.
 */
static void sim_logger(avr_t *a, const int level, const char *format, va_list ap) {
    (void)a;
    if (level == LOG_ERROR || level == LOG_WARNING) {
        fputs("beacon-avrsim: simavr: ", stderr);
        vfprintf(stderr, format, ap);
    }
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long) {
    (void)a, (void)how_long;
}

static void usage(void) {
    puts("usage: beacon-avrsim [options]\n"
         "  --elf FILE          application ELF (default firmware/build/avr/beacon.elf)\n"
         "  --bootloader HEX    load a bootloader (optiboot) at its address; reset vectors to it\n"
         "  --uart-pty          bridge USART0 to a new pty; first stdout line 'pty: /dev/pts/N'\n"
         "  --reset-on-open     emulate the DTR auto-reset of an Arduino-style board: after the\n"
         "                      host opens the pty, an external reset precedes its first byte\n"
         "                      (a pty has no DTR line)\n"
         "  --trace FILE        LED edge trace (DESIGN.md format, SPEC section 5)\n"
         "  --eeprom FILE       EEPROM image (1024 bytes), loaded at start, saved on every write\n"
         "  --duration S        simulated seconds, then exit (default: until SIGINT/SIGTERM)\n"
         "  --realtime          pace the simulation to the wall clock\n"
         "  --bus-log FILE      RS-485 log: 't_ns de L', 't_ns tx 0xBB start_ns end_ns',\n"
         "                      't_ns rx 0xBB', 't_ns reset N', 't_ns hang', 't_ns second N'\n"
         "  --hang-at S         write the hang key to GPIOR2 at S seconds (beacon-faults.elf)\n"
         "  --flash-dump FILE   write the 32 KB flash image on exit\n"
         "  --quiet             no summary on stderr");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"elf", required_argument, 0, 'e'},
                                             {"trace", required_argument, 0, 't'},
                                             {"eeprom", required_argument, 0, 'E'},
                                             {"duration", required_argument, 0, 'd'},
                                             {"realtime", no_argument, 0, 'r'},
                                             {"uart-pty", no_argument, 0, 'p'},
                                             {"bootloader", required_argument, 0, 'b'},
                                             {"reset-on-open", no_argument, 0, 'R'},
                                             {"flash-dump", required_argument, 0, 'f'},
                                             {"bus-log", required_argument, 0, 'l'},
                                             {"hang-at", required_argument, 0, 'H'},
                                             {"quiet", no_argument, 0, 'q'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    int c;
    char *end;
    while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
        switch (c) {
        case 'e':
            opt.elf = optarg;
            break;
        case 't':
            opt.trace = optarg;
            break;
        case 'E':
            opt.eeprom = optarg;
            break;
        case 'd':
            opt.duration = strtod(optarg, &end);
            if (*end || !(opt.duration > 0))
                die("--duration expects a positive number of seconds, got", optarg);
            break;
        case 'H':
            opt.hang_at = strtod(optarg, &end);
            if (*end || !(opt.hang_at >= 0))
                die("--hang-at expects a number of seconds, got", optarg);
            break;
        case 'r':
            opt.realtime = 1;
            break;
        case 'p':
            opt.uart_pty = 1;
            break;
        case 'b':
            opt.bootloader = optarg;
            break;
        case 'R':
            opt.reset_on_open = 1;
            break;
        case 'f':
            opt.flash_dump = optarg;
            break;
        case 'l':
            opt.bus_log = optarg;
            break;
        case 'q':
            opt.quiet = 1;
            break;
        case 'h':
            usage();
            return 0;
        default:
            fprintf(stderr, "beacon-avrsim: error: bad option (see --help)\n");
            return 2;
        }
    }
    if (optind < argc)
        die("unexpected argument", argv[optind]);
    if (!opt.elf)
        opt.elf = BEACON_DEFAULT_ELF;

    avr_global_logger_set(sim_logger);
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        die("simavr has no atmega328p core", NULL);
    avr_init(avr);
    avr->frequency = CLOCK_HZ;
    avr->log = LOG_ERROR;
    avr->sleep = no_sleep;

    if (strcmp(opt.elf, "none") != 0) {
        if (access(opt.elf, R_OK) != 0)
            die("cannot read the ELF file", opt.elf);
        static elf_firmware_t fw;
        memset(&fw, 0, sizeof fw);
        if (elf_read_firmware(opt.elf, &fw) != 0)
            die("not a loadable AVR ELF file", opt.elf);
        fw.frequency = CLOCK_HZ;
        avr_load_firmware(avr, &fw);
    }
    avr->codeend = avr->flashend;
    if (opt.bootloader) {
        uint32_t base = load_hex_into_flash(opt.bootloader);
        if (base < 0x7000u)
            die("bootloader does not start in the boot section (>= 0x7000)", opt.bootloader);
        avr->reset_pc = base; /* BOOTRST fuse programmed */
        avr->pc = base;
    }
    if (opt.eeprom)
        load_eeprom();
    if (opt.bus_log) {
        bus_log = fopen(opt.bus_log, "w");
        if (!bus_log)
            die("cannot write the bus log", opt.bus_log);
        setvbuf(bus_log, NULL, _IOLBF, 0); /* readable while the simulation runs */
    }

    /* hooks */
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('1'), TIMER_IRQ_OUT_COMP),
                            on_compare, (void *)(uintptr_t)0);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('1'), TIMER_IRQ_OUT_COMP + 1),
                            on_compare, (void *)(uintptr_t)1);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), IOPORT_IRQ_REG_PORT),
                            on_portb, NULL);
    avr_irq_register_notify(
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(RD_PIN_RS485_DE_LETTER), RD_PIN_RS485_DE_BIT),
        on_de, NULL);
    wrap_write(A_TCCR1A, hook_tccr1a, &w_tccr1a);
    wrap_write(A_TCCR1B, hook_tccr1b, &w_tccr1b);
    wrap_write(A_EECR, hook_eecr, &w_eecr);
    debug_ocr = getenv("AVRSIM_DEBUG_OCR") != NULL;
    if (debug_ocr) {
        wrap_write(A_OCR1AL, hook_ocr_dbg, &w_ocr1al);
        wrap_write(A_OCR1BL, hook_ocr_dbg, &w_ocr1bl);
    }
    avr_register_io_write(avr, A_TCCR1C, hook_tccr1c, NULL);
    avr_register_io_write(avr, A_GPIOR2, hook_gpior2, NULL);
    compare_vector[0] = find_vector(11); /* TIMER1_COMPA */
    compare_vector[1] = find_vector(12); /* TIMER1_COMPB */
    core_reset = avr->reset;
    avr->reset = on_reset;

    uint32_t flags = 0; /* no console echo, no polling sleeps */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_uart_out, NULL);
    if (opt.uart_pty)
        open_pty();

    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    uint64_t limit = opt.duration > 0 ? (uint64_t)(opt.duration * CLOCK_HZ) : UINT64_MAX;
    uint64_t hang_cycle = opt.hang_at >= 0 ? (uint64_t)(opt.hang_at * CLOCK_HZ) : UINT64_MAX;
    struct timespec wall0;
    clock_gettime(CLOCK_MONOTONIC, &wall0);
    int crashed = 0;
    uint64_t next_second = CLOCK_HZ;
    while (!stop_requested && avr->cycle < limit) {
        uint64_t slice_end = avr->cycle + SLICE_CYCLES;
        while (avr->cycle < slice_end) {
            int st = avr_run(avr);
            if (st == cpu_Done || st == cpu_Crashed) {
                crashed = 1;
                break;
            }
            if (rxq_head != rxq_tail)
                inject_rx();
        }
        if (crashed)
            break;
        if (avr->cycle >= hang_cycle) {
            avr->data[A_GPIOR2] = HANG_KEY;
            hang_cycle = UINT64_MAX;
            if (bus_log)
                fprintf(bus_log, "%lld hang\n", (long long)ns_of_cycles(avr->cycle));
        }
        if (bus_log && avr->cycle >= next_second) { /* heartbeat: simulated time for live readers */
            fprintf(bus_log, "%lld second %llu\n", (long long)ns_of_cycles(avr->cycle),
                    (unsigned long long)(avr->cycle / CLOCK_HZ));
            next_second += CLOCK_HZ;
        }
        service_pty();
        if (eeprom_dirty)
            save_eeprom();
        if (opt.realtime) {
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            int64_t wall_ns =
                (now.tv_sec - wall0.tv_sec) * 1000000000LL + (now.tv_nsec - wall0.tv_nsec);
            int64_t ahead = ns_of_cycles(avr->cycle) - wall_ns;
            if (ahead > 200000) {
                struct timespec d = {ahead / 1000000000LL, ahead % 1000000000LL};
                nanosleep(&d, NULL);
            }
        }
    }
    write_trace();
    save_eeprom();
    if (opt.flash_dump)
        write_atomic(opt.flash_dump, avr->flash, avr->flashend + 1u);
    if (bus_log)
        fclose(bus_log);
    if (!opt.quiet)
        fprintf(stderr, "beacon-avrsim: %.6f s simulated, %zu edge events, %u resets%s\n",
                (double)avr->cycle / CLOCK_HZ, n_events, resets, crashed ? ", CPU crashed" : "");
    return crashed ? 1 : 0;
}
