/* simnote.c - see simnote.h. */
#include <avr/io.h>

#include "simnote.h"

static void put(char ch) {
    GPIOR2 = (uint8_t)ch;
}

static void put_str(const char *s) {
    while (*s)
        put(*s++);
}

static void put_u64(uint64_t v) {
    char buf[21];
    uint8_t n = 0;
    do {
        buf[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n)
        put(buf[--n]);
}

static void put_kv(const char *key, uint64_t v) {
    put_str(key);
    put('=');
    put_u64(v);
    put(' ');
}

#ifndef RD_STUB_CORE
#include "encoder.h"

static uint8_t last_sum;
static uint8_t noted;

/* A cheap fingerprint of what is transmitted: the live config and the channels' program slots. */
static uint8_t fingerprint(const rd_app *app) {
    const uint8_t *p = (const uint8_t *)&app->live;
    uint8_t sum = (uint8_t)(app->ch[0].slot * 31u + app->ch[1].slot);
    for (uint16_t i = 0; i < sizeof app->live; i++)
        sum = (uint8_t)((sum << 1 | sum >> 7) ^ p[i]);
    return sum;
}

void rd_avr_sim_note_config(rd_app *app) {
    const rd_config *c = &app->live;
    put_kv("id", c->beacon_id);
    put_kv("bits", c->id_bits);
    put_str("coding=");
    put_str(rd_coding_name(c->coding));
    put_str(" header=");
    put_str(rd_header_name(c->header));
    put_str(" led_keys=");
    put_str(rd_keys_name(c->led_keys));
    put(' ');
    put_kv("symbol_period_q16", c->symbol_period);
    put_kv("carrier_n", c->carrier_n);
    put_kv("hf_half_period", c->hf_half_period);
    put_kv("fps_nominal_centi", c->fps_nominal);
    put_kv("address", c->modbus_address);
    put_kv("program_error", app->program_error);
    put('\n');
    last_sum = fingerprint(app);
    noted = 1;
}

uint8_t rd_avr_sim_note_due(const rd_app *app) {
    return !noted || fingerprint(app) != last_sum;
}
#else
void rd_avr_sim_note_config(rd_app *app) {
    put_kv("id", app->beacon_id);
    put_kv("bits", app->id_bits);
    put_str("coding=rupsook header=long led_keys=ring_dot ");
    put_kv("symbol_period_q16", (uint32_t)app->period_q16);
    put('\n');
}

uint8_t rd_avr_sim_note_due(const rd_app *app) {
    (void)app;
    return 0;
}
#endif
