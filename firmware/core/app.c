/* app.c - commissioning + program slots + per-channel edge generators (see app.h). */
#include "app.h"

#include <string.h>

enum { WANT_APPLY = 1, WANT_IDENTIFY = 2 };

#ifdef RD_BUS_CAN /* the CAN variant's commissioning API (canopen.h) */
#define rd_comm_init rd_co_init
#define rd_comm_poll rd_co_poll
#define rd_comm_identify_seconds rd_co_identify_seconds
#define rd_comm_set_status rd_co_set_status
#endif

static uint8_t bit(uint8_t slot) {
    return (uint8_t)(1u << slot);
}

/* Slots the channels use now or will use for packets already decided (interrupt context). */
static void update_busy(rd_app *app) {
    uint8_t lo = app->ch[0].pkt, hi = app->lead_pkt;
    if ((uint8_t)(hi - app->ch[1].pkt) > (uint8_t)(hi - lo))
        lo = app->ch[1].pkt;
    uint8_t mask = 0;
    for (uint8_t n = lo;; n++) {
        uint8_t s = app->hist_slot[n & (RD_APP_HISTORY - 1)];
        mask |= bit(s);
        if (app->limit[s])
            mask |= bit(app->then_slot[s]);
        if (n == hi)
            break;
    }
    app->busy_mask = mask;
}

/* Channel c has finished its packet: choose the program of its next packet (interrupt context). */
static void next_packet(rd_app *app, rd_app_ch *c) {
    uint8_t n = (uint8_t)(c->pkt + 1u);
    if (n == (uint8_t)(app->lead_pkt + 1u)) { /* first channel at this boundary: decide */
        uint8_t cur = app->hist_slot[app->lead_pkt & (RD_APP_HISTORY - 1)];
        uint8_t slot = cur, restart = 0;
        uint8_t p = app->pending;
        if (p) {
            slot = (uint8_t)(p - 1u);
            app->pending = 0;
            restart = 1;
        } else if (app->limit[cur] && app->lead_count >= app->limit[cur]) {
            slot = app->then_slot[cur];
            restart = 1;
        }
        app->lead_count = restart ? 1 : (uint16_t)(app->lead_count + 1u);
        app->hist_slot[n & (RD_APP_HISTORY - 1)] = slot;
        app->hist_restart[n & (RD_APP_HISTORY - 1)] = restart;
        app->lead_pkt = n;
    }
    c->slot = app->hist_slot[n & (RD_APP_HISTORY - 1)];
    if (app->hist_restart[n & (RD_APP_HISTORY - 1)])
        rd_eg_restart(&c->eg);
    c->pkt = n;
    update_busy(app);
}

rd_edge rd_app_next_edge(rd_app *app, uint8_t channel) {
    rd_app_ch *c = &app->ch[channel];
    rd_edge e;
    while (rd_eg_next(&c->eg, &app->prog[c->slot], channel, &e) != RD_EG_EDGE)
        next_packet(app, c);
    return e;
}

uint16_t rd_app_take_hf_run(rd_app *app, uint8_t channel, uint16_t *half_period) {
    rd_app_ch *c = &app->ch[channel];
    const rd_program *p = &app->prog[c->slot];
    *half_period = p->hf_half;
    return rd_eg_take_hf_run(&c->eg, p, 0xFFFFu);
}

/* A slot neither the channels nor the live config use, or 0xFF (main loop; pending is 0). */
static uint8_t free_slot(const rd_app *app) {
    uint8_t busy = (uint8_t)(app->busy_mask | bit(app->cfg_slot));
    for (uint8_t s = 0; s < RD_APP_SLOTS; s++)
        if (!(busy & bit(s)))
            return s;
    return 0xFF;
}

static void publish_status(rd_app *app) {
    uint16_t st = rd_app_status(app);
    if (st != app->status) {
        app->status = st;
        rd_comm_set_status(&app->comm, st);
    }
}

uint16_t rd_app_status(const rd_app *app) {
    uint8_t cur = app->hist_slot[app->lead_pkt & (RD_APP_HISTORY - 1)];
    uint16_t st = 0;
    if (app->program_error)
        st |= RD_APP_ST_CONFIG_INVALID | (uint16_t)((uint16_t)app->program_error << 8);
    else if (cur == app->cfg_slot)
        st |= RD_APP_ST_RUNNING;
    if (app->want || app->pending)
        st |= RD_APP_ST_PENDING;
    if (cur != app->cfg_slot && app->limit[cur])
        st |= RD_APP_ST_IDENTIFY;
    return st;
}

/* Starts deferred program changes once the previous one has been taken (main loop). */
static void service(rd_app *app) {
    if (!app->want || app->pending)
        return;
    uint8_t s = free_slot(app);
    if (s == 0xFF)
        return; /* the channels still use the older slots: retry on the next poll */
    if (app->want & WANT_APPLY) {
        app->want &= (uint8_t)~WANT_APPLY;
        app->program_error = (uint8_t)rd_program_build(&app->prog[s], &app->live);
        app->limit[s] = 0;
        app->cfg_slot = s;
    } else {
        app->want &= (uint8_t)~WANT_IDENTIFY;
        uint16_t secs = rd_comm_identify_seconds(&app->comm);
        rd_program_build_identify(&app->prog[s], app->tick_hz);
        /* one packet = one 1/2 s blink period: 2 packets per second */
        app->limit[s] = secs > 0x7FFF ? 0xFFFE : (uint16_t)(2u * secs);
        if (app->limit[s] == 0)
            app->limit[s] = 1;
        app->then_slot[s] = app->cfg_slot;
        app->identify_slot = s;
    }
    app->pending = (uint8_t)(s + 1u); /* published: the next packet boundary takes it */
}

void rd_app_init(rd_app *app, const rd_port *port) {
    memset(app, 0, sizeof *app);
    app->port = port;
    app->tick_hz = port->tick_hz ? port->tick_hz : RD_REG_CLOCK_HZ;
    rd_comm_init(&app->comm, port, &app->live);
    app->cfg_slot = 0;
    app->program_error = (uint8_t)rd_program_build(&app->prog[0], &app->live);
    for (uint8_t ch = 0; ch < RD_CHANNELS; ch++) {
        rd_eg_start(&app->ch[ch].eg, 0);
        app->ch[ch].slot = 0;
        app->ch[ch].pkt = 0;
    }
    app->hist_slot[0] = 0;
    app->hist_restart[0] = 1;
    app->lead_pkt = 0;
    app->lead_count = 1;
    app->busy_mask = bit(0);
    app->status = 0xFFFF;
    publish_status(app);
}

#ifdef RD_BUS_CAN
void rd_app_can_rx(rd_app *app, const rd_can_frame *f) {
    rd_co_rx(&app->comm, f);
}
#else
void rd_app_rx(rd_app *app, uint8_t byte, uint32_t t_us) {
    rd_comm_rx(&app->comm, byte, t_us);
}
#endif

void rd_app_poll(rd_app *app, uint32_t now_us) {
    uint8_t ev = rd_comm_poll(&app->comm, now_us);
    if (ev & RD_EV_APPLY)
        app->want |= WANT_APPLY;
    if (ev & RD_EV_IDENTIFY)
        app->want |= WANT_IDENTIFY;
    service(app);
    publish_status(app);
    if ((ev & RD_EV_REBOOT) && app->port->reboot)
        app->port->reboot(app->port->ctx);
    if (ev & RD_EV_BOOTLOADER) /* only offered when the port has it (regs.c) */
        app->port->reboot_to_bootloader(app->port->ctx, app->live.modbus_address);
}
