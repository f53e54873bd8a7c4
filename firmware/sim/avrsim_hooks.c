/* avrsim_hooks.c - register write hooks: what the harness needs to see of the firmware's own I/O
 * (Timer1 control and force compare, EEPROM writes, configuration notes on GPIOR2) and the reset.
 */
#include <stdlib.h>
#include <string.h>

#include "avrsim.h"

#define EXTRF_BIT 1

typedef struct wrapped {
    avr_io_write_t c;
    void *param;
} wrapped;

static wrapped w_tccr1a, w_tccr1b, w_eecr, w_ocr1al, w_ocr1bl;
int eeprom_dirty;
unsigned hooks_resets, hooks_notes;

static void call_orig(avr_t *a, avr_io_addr_t addr, uint8_t v, wrapped *w) {
    if (w->c)
        w->c(a, addr, v, w->param);
    else
        a->data[addr] = v;
}

/* Puts `mine` in front of simavr's own write handler of `addr`. */
static void wrap_write(uint16_t addr, avr_io_write_t mine, wrapped *save) {
    int io = AVR_DATA_TO_IO(addr);
    save->c = avr->io[io].w.c;
    save->param = avr->io[io].w.param;
    avr->io[io].w.c = mine;
    avr->io[io].w.param = save;
}

static void hook_tccr1a(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    call_orig(a, addr, v, param);
    pins_update(0, a->cycle);
    pins_update(1, a->cycle);
}

static void hook_tccr1b(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    int was = (a->data[A_TCCR1B] & 7u) != 0;
    call_orig(a, addr, v, param);
    int now = (a->data[A_TCCR1B] & 7u) != 0;
    if (was != now)
        pins_timer_control(now, a->cycle);
}

/* FOC1A/FOC1B (force output compare): applies the compare mode to the latch without a match.
 * simavr 1.6 does not model it; the hardware does. */
static void hook_tccr1c(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)param;
    a->data[addr] = v & 0x3Fu; /* FOC bits read as zero */
    pins_force_compare(v, a->cycle);
}

/* OCR1xL: the 16-bit value takes effect here (the high byte was written before, into TEMP). */
static void hook_ocr(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    call_orig(a, addr, v, param);
    uint8_t ch = addr == A_OCR1BL;
    pins_ocr_written(ch);
    if (debug_ocr)
        fprintf(stderr, "ocr ch=%u at +%llu after match\n", ch,
                (unsigned long long)(a->cycle - pins_last_match(ch)));
}

static void hook_eecr(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    call_orig(a, addr, v, param);
    if (v & 0x02u) /* EEPE */
        eeprom_dirty = 1;
}

/* ------------------------------------------------------------------ configuration notes */

/* The firmware writes 'key=value key=value ...\n' to GPIOR2 whenever its program changes
 * (port/avr/simnote.h); the newest complete note is the configuration the trace header shows. */
static char note_buf[512];
static size_t note_len;
static rh_trace_config note_config;
static char note_coding[16], note_header[16], note_keys[16];
static int have_note;

static void copy_name(char *dst, size_t n, const char *v) {
    snprintf(dst, n, "%s", v);
}

static void parse_note(char *line) {
    rh_trace_config c = {.coding = note_coding, .header = note_header, .led_keys = note_keys};
    for (char *tok = strtok(line, " "); tok; tok = strtok(NULL, " ")) {
        char *eq = strchr(tok, '=');
        if (!eq)
            continue;
        *eq = '\0';
        const char *k = tok, *v = eq + 1;
        unsigned long long n = strtoull(v, NULL, 10);
        if (!strcmp(k, "id"))
            c.beacon_id = (unsigned)n;
        else if (!strcmp(k, "bits"))
            c.id_bits = (unsigned)n;
        else if (!strcmp(k, "coding"))
            copy_name(note_coding, sizeof note_coding, v);
        else if (!strcmp(k, "header"))
            copy_name(note_header, sizeof note_header, v);
        else if (!strcmp(k, "led_keys"))
            copy_name(note_keys, sizeof note_keys, v);
        else if (!strcmp(k, "symbol_period_q16"))
            c.symbol_period_q16 = n;
        else if (!strcmp(k, "carrier_n"))
            c.carrier_n = (unsigned)n;
        else if (!strcmp(k, "hf_half_period"))
            c.hf_half_period = (unsigned)n;
        else if (!strcmp(k, "fps_nominal_centi"))
            c.fps_nominal_centi = (unsigned)n;
        else if (!strcmp(k, "address"))
            c.address = (unsigned)n;
        else if (!strcmp(k, "program_error"))
            c.program_error = (unsigned)n;
    }
    note_config = c;
    have_note = 1;
}

static void hook_gpior2(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)param;
    a->data[addr] = v;
    if (v == '\n') {
        note_buf[note_len] = '\0';
        note_len = 0;
        parse_note(note_buf);
        hooks_notes++;
    } else if (note_len + 1 < sizeof note_buf) {
        note_buf[note_len++] = (char)v;
    }
}

const rh_trace_config *hooks_config(void) {
    return have_note ? &note_config : NULL;
}

/* ------------------------------------------------------------------ reset */

static void (*core_reset)(avr_t *);
static int next_reset_external;

static void on_reset(avr_t *a) {
    if (core_reset)
        core_reset(a);
    hooks_resets++;
    if (next_reset_external) {
        a->data[A_MCUSR] |= 1u << EXTRF_BIT;
        next_reset_external = 0;
    }
    pins_reset(a->cycle);
    if (bus_log)
        fprintf(bus_log, "%llu reset %u\n", (unsigned long long)avrsim_ns(a->cycle), hooks_resets);
}

void hooks_external_reset(void) {
    next_reset_external = 1;
    avr_reset(avr);
}

void hooks_attach(void) {
    wrap_write(A_TCCR1A, hook_tccr1a, &w_tccr1a);
    wrap_write(A_TCCR1B, hook_tccr1b, &w_tccr1b);
    wrap_write(A_EECR, hook_eecr, &w_eecr);
    wrap_write(A_OCR1AL, hook_ocr, &w_ocr1al);
    wrap_write(A_OCR1BL, hook_ocr, &w_ocr1bl);
    avr_register_io_write(avr, A_TCCR1C, hook_tccr1c, NULL);
    avr_register_io_write(avr, A_GPIOR2, hook_gpior2, NULL);
    core_reset = avr->reset;
    avr->reset = on_reset;
}
