/* app_stub.c - minimal stand-in core (see stub/app.h): RUPSOOK long header, ID 0x0B5, 9 bits,
 * symbol period 30 fps / (M + 0.55) in Q16 ticks; edges from S_k = k * P exactly (SPEC §4). */
#include "app.h"

void rd_app_init(rd_app *app, const rd_port *port) {
    static const char header[] = "LHHHL";
    app->port = port;
    app->beacon_id = 0x0B5;
    app->id_bits = 9;
    uint8_t n = 0;
    for (uint8_t i = 0; i < 5; i++)
        app->pattern[n++] = header[i] == 'H';
    for (int8_t b = (int8_t)(app->id_bits - 1); b >= 0; b--) {
        uint8_t bit = (uint8_t)((app->beacon_id >> b) & 1u);
        app->pattern[n++] = bit; /* 1 -> HL, 0 -> LH */
        app->pattern[n++] = !bit;
    }
    app->nsym = n;
    /* T_B = (16e6 / 30) / (23 + 0.55) ticks */
    app->period_q16 = (uint64_t)((16000000.0 / 30.0) / (n + 0.55) * 65536.0);
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++) {
        app->sym[ch] = 0;
        app->level[ch] = 0xFF;
    }
    port->uart_config(port->ctx, 19200, 2);
}

void rd_app_rx(rd_app *app, uint8_t byte, uint32_t t_us) {
    (void)app;
    (void)byte;
    (void)t_us;
}

void rd_app_poll(rd_app *app, uint32_t now_us) {
    (void)app;
    (void)now_us;
}

rd_edge rd_app_next_edge(rd_app *app, uint8_t ch) {
    for (;;) {
        uint32_t k = app->sym[ch]++;
        uint8_t logical = app->pattern[k % app->nsym];
        uint8_t level = ch == RD_CH_RING ? logical : (uint8_t)!logical;
        if (level != app->level[ch]) {
            app->level[ch] = level;
            rd_edge e = {(uint32_t)((k * app->period_q16) >> 16), level};
            return e;
        }
    }
}
