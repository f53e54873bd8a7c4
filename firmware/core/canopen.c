/* canopen.c - the CANopen node: NMT, heartbeat, EMCY, CAN settings, frame dispatch (canopen.h). */
#include "canopen.h"

#include "app.h"

#define SETTINGS_TAG 0x52u /* top byte of a stored settings value ("R"); 0: nothing stored */

/* CiA 305 bit timing table: index -> kbit/s (0: not supported by the beacon) */
uint32_t rd_co_bitrate(uint8_t bit_timing) {
    switch (bit_timing) {
    case 2:
        return 500000UL;
    case 3:
        return 250000UL;
    case 4:
        return 125000UL;
    default:
        return 0;
    }
}

uint8_t rd_co_bit_timing_of(uint32_t bitrate) {
    for (uint8_t i = 2; i <= 4; i++)
        if (rd_co_bitrate(i) == bitrate)
            return i;
    return 0xFF;
}

void rd_co_send(rd_co *c, uint16_t id, const uint8_t *data, uint8_t dlc) {
    if (c->lss.switching || !c->port->can_send)
        return; /* activate bit timing: silent until the new rate is in use everywhere */
    rd_can_frame f;
    f.id = id;
    f.dlc = dlc;
    f.rtr = 0;
    for (uint8_t i = 0; i < 8; i++)
        f.data[i] = i < dlc ? data[i] : 0;
    c->port->can_send(c->port->ctx, &f);
}

void rd_co_emcy(rd_co *c, uint16_t code, uint16_t info) {
    c->error_register = code == RD_EMCY_NONE ? 0 : 0x01; /* bit 0: generic error */
    if (c->nmt != RD_NMT_PREOP && c->nmt != RD_NMT_OPERATIONAL)
        return;
    uint8_t d[8] = {(uint8_t)code,
                    (uint8_t)(code >> 8),
                    c->error_register,
                    (uint8_t)info,
                    (uint8_t)(info >> 8),
                    0,
                    0,
                    0};
    rd_co_send(c, (uint16_t)(RD_CO_COB_EMCY + c->node_id), d, 8);
}

static void boot_up(rd_co *c) {
    c->nmt = RD_NMT_PREOP;
    uint8_t zero = 0;
    rd_co_send(c, (uint16_t)(RD_CO_COB_HEARTBEAT + c->node_id), &zero, 1);
    c->next_heartbeat_us = c->now_us + (uint32_t)c->heartbeat_ms * 1000u;
    if (c->config_invalid)
        rd_co_emcy(c, RD_EMCY_DATA_SET, (uint16_t)(RD_ERR_PROGRAM + c->config_invalid));
}

void rd_co_reset_comm(rd_co *c) {
    c->sdo.state = 0;
    c->lss.configuring = 0;
    c->lss.selective = 0;
    c->node_id = c->lss.pending_node;
    c->heartbeat_ms = RD_CO_HEARTBEAT_MS;
    if (c->node_id == RD_CO_NODE_UNSET) {
        c->nmt = RD_NMT_BOOT; /* no node-ID: only LSS until one is configured */
        return;
    }
    boot_up(c);
}

uint8_t rd_co_settings_protected(const rd_co *c) {
    return (uint8_t)(c->store.key.set && !c->regs.unlocked &&
                     (c->settings.value >> 24) == SETTINGS_TAG &&
                     (uint8_t)c->settings.value != RD_CO_NODE_UNSET);
}

uint8_t rd_co_store_settings(rd_co *c, uint8_t node_id, uint8_t bit_timing) {
    uint32_t v = ((uint32_t)SETTINGS_TAG << 24) | ((uint32_t)bit_timing << 8) | node_id;
    rd_nv_store(&c->settings, c->port, v);
    return (uint8_t)(c->settings.value != v);
}

void rd_co_init(rd_co *c, const rd_port *port, rd_config *live) {
    c->port = port;
    uint8_t slot = rd_store_load(&c->store, port, live);
    rd_regs_init(&c->regs, live, port, &c->store, 0, (uint8_t)(slot != RD_STORE_NONE));
    c->sdo.state = 0;
    c->lss.switching = 0;
    c->lss.fastscan_pos = 0;
    c->error_register = 0;
    c->config_invalid = 0;
    c->now_us = c->last_poll_us = c->sub_us = c->uptime_s = 0;
    c->polled = 0;
    c->events = 0;
    rd_nv_load(&c->settings, port, RD_CO_NV_SETTINGS);
    uint32_t v = c->settings.value;
    uint8_t node = RD_CO_NODE_UNSET, bt = rd_co_bit_timing_of(RD_CO_DEFAULT_BITRATE);
    if ((v >> 24) == SETTINGS_TAG) {
        uint8_t n = (uint8_t)v, b = (uint8_t)(v >> 8);
        if ((n >= 1 && n <= 127) || n == RD_CO_NODE_UNSET)
            node = n;
        if (rd_co_bitrate(b))
            bt = b;
    }
    c->bit_timing = c->lss.pending_bt = bt;
    c->lss.pending_node = node;
    if (port->can_config)
        port->can_config(port->ctx, rd_co_bitrate(bt));
    if (live->osccal <= 0xFFu && port->set_osccal)
        port->set_osccal(port->ctx, (uint8_t)live->osccal);
    rd_co_reset_comm(c);
}

/* NMT node control (CiA 301 §7.2.8.3.1): [command, node-ID or 0 for all] */
static void nmt_rx(rd_co *c, const rd_can_frame *f) {
    if (f->dlc != 2 || f->rtr || c->node_id == RD_CO_NODE_UNSET)
        return;
    if (f->data[1] != 0 && f->data[1] != c->node_id)
        return;
    switch (f->data[0]) {
    case 0x01:
        c->nmt = RD_NMT_OPERATIONAL;
        break;
    case 0x02:
        c->nmt = RD_NMT_STOPPED;
        c->sdo.state = 0;
        break;
    case 0x80:
        c->nmt = RD_NMT_PREOP;
        break;
    case 0x81: /* reset node: the application restarts (port->reboot) */
        c->events |= RD_EV_REBOOT;
        break;
    case 0x82:
        rd_co_reset_comm(c);
        break;
    default:
        break; /* unknown command: ignored */
    }
}

void rd_co_rx(rd_co *c, const rd_can_frame *f) {
    if (f->id == RD_CO_COB_NMT)
        nmt_rx(c, f);
    else if (f->id == RD_CO_COB_LSS_RX)
        rd_lss_rx(c, f);
    else if (c->node_id != RD_CO_NODE_UNSET && f->id == (uint16_t)(RD_CO_COB_SDO_RX + c->node_id) &&
             (c->nmt == RD_NMT_PREOP || c->nmt == RD_NMT_OPERATIONAL))
        rd_sdo_rx(c, f);
    c->events |= rd_regs_take_events(&c->regs);
}

uint8_t rd_co_poll(rd_co *c, uint32_t now_us) {
    int32_t d = (int32_t)(now_us - c->last_poll_us);
    if (!c->polled) /* the boot-up happened at the port's "now": the heartbeat counts from it */
        c->next_heartbeat_us = now_us + (uint32_t)c->heartbeat_ms * 1000u;
    if (!c->polled || d >= 0) { /* a clock that steps back is ignored */
        if (c->polled)
            c->sub_us += (uint32_t)d;
        while (c->sub_us >= 1000000ul) {
            c->sub_us -= 1000000ul;
            c->uptime_s++;
        }
        c->polled = 1;
        c->last_poll_us = now_us;
    }
    c->now_us = now_us;
    rd_regs_tick(&c->regs, c->uptime_s);
    rd_lss_poll(c);
    rd_sdo_poll(c);
    if (c->heartbeat_ms && c->node_id != RD_CO_NODE_UNSET && c->nmt != RD_NMT_BOOT &&
        (int32_t)(now_us - c->next_heartbeat_us) >= 0) {
        c->next_heartbeat_us = now_us + (uint32_t)c->heartbeat_ms * 1000u;
        uint8_t st = c->nmt;
        rd_co_send(c, (uint16_t)(RD_CO_COB_HEARTBEAT + c->node_id), &st, 1);
    }
    c->events |= rd_regs_take_events(&c->regs);
    uint8_t ev = c->events;
    c->events = 0;
    return ev;
}

uint16_t rd_co_identify_seconds(const rd_co *c) {
    return c->regs.identify_seconds;
}

void rd_co_set_status(rd_co *c, uint16_t app_status_bits) {
    c->regs.app_status = app_status_bits;
    uint8_t invalid =
        (app_status_bits & RD_APP_ST_CONFIG_INVALID) ? (uint8_t)(app_status_bits >> 8) : 0;
    if (invalid == c->config_invalid)
        return;
    c->config_invalid = invalid;
    if (invalid)
        rd_co_emcy(c, RD_EMCY_DATA_SET, (uint16_t)(RD_ERR_PROGRAM + invalid));
    else if (c->error_register)
        rd_co_emcy(c, RD_EMCY_NONE, 0);
}
