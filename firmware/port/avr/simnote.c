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

static void put_u32(uint32_t v) {
    char buf[11];
    uint8_t n = 0;
    do {
        buf[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n)
        put(buf[--n]);
}

static void put_kv(const char *key, uint32_t v) {
    put_str(key);
    put('=');
    put_u32(v);
    put(' ');
}

#ifdef RD_STUB_CORE
void rd_avr_sim_note_config(rd_app *app) {
    put_kv("id", app->beacon_id);
    put_kv("bits", app->id_bits);
    put_str("coding=rupsook header=long led_keys=ring_dot ");
    put_kv("symbol_period_q16", (uint32_t)app->period_q16);
    put('\n');
}

uint8_t rd_avr_sim_note_due(void) {
    return 0;
}
#endif
