/* canopen_lss.c - LSS slave (CiA 305): switch state global/selective, configure node-ID and bit
 * timing, activate bit timing, store, inquire identity and node-ID, identify non-configured
 * slave, fastscan.
 *
 * Requests are 8-byte frames on 0x7E5, answers go to 0x7E4; other lengths, remote frames and
 * unknown command specifiers are ignored (an LSS slave never answers what it does not serve).
 * The LSS address is the identity object 0x1018: vendor, product, revision, serial (the low 32 bits
 * of the beacon serial).
 */
#include "canopen.h"

enum {
    CS_SWITCH_GLOBAL = 0x04,
    CS_CONFIGURE_NODE_ID = 0x11,
    CS_CONFIGURE_BIT_TIMING = 0x13,
    CS_ACTIVATE_BIT_TIMING = 0x15,
    CS_STORE = 0x17,
    CS_SELECTIVE_VENDOR = 0x40, /* .. 0x43 serial */
    CS_SELECTIVE_RESPONSE = 0x44,
    CS_IDENTIFY_NON_CONFIGURED = 0x4C,
    CS_IDENTIFY_SLAVE = 0x4F,
    CS_NON_CONFIGURED_SLAVE = 0x50,
    CS_FASTSCAN = 0x51,
    CS_INQUIRE_VENDOR = 0x5A, /* .. 0x5D serial */
    CS_INQUIRE_NODE_ID = 0x5E
};

/* Error codes of configure/store answers */
enum { LSS_OK = 0, LSS_OUT_OF_RANGE = 1, LSS_STORE_FAILED = 2, LSS_SPECIFIC = 0xFF };
enum { LSS_SPEC_LOCKED = 1 }; /* implementation-specific error: store needs the unlock */

/* Part `i` (0 vendor, 1 product, 2 revision, 3 serial) of the LSS address. */
static uint32_t lss_address(const rd_co *c, uint8_t i) {
    const uint8_t *s = c->regs.cred.serial;
    switch (i) {
    case 0:
        return RD_CO_VENDOR_ID;
    case 1:
        return RD_CO_PRODUCT_CODE;
    case 2:
        return RD_CO_REVISION;
    default:
        return ((uint32_t)s[4] << 24) | ((uint32_t)s[5] << 16) | ((uint32_t)s[6] << 8) | s[7];
    }
}

static void answer(rd_co *c, uint8_t cs, uint8_t b1, uint8_t b2) {
    uint8_t d[8] = {cs, b1, b2, 0, 0, 0, 0, 0};
    rd_co_send(c, RD_CO_COB_LSS_TX, d, 8);
}

static void answer32(rd_co *c, uint8_t cs, uint32_t v) {
    uint8_t d[8] = {cs, (uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24), 0,
                    0,  0};
    rd_co_send(c, RD_CO_COB_LSS_TX, d, 8);
}

static uint8_t unconfigured(const rd_co *c) {
    return (uint8_t)(c->node_id == RD_CO_NODE_UNSET && c->lss.pending_node == RD_CO_NODE_UNSET);
}

/* Back to waiting: a node without an active node-ID takes the configured one and boots. */
static void to_waiting(rd_co *c) {
    c->lss.configuring = 0;
    c->lss.selective = 0;
    if (c->node_id == RD_CO_NODE_UNSET && c->lss.pending_node != RD_CO_NODE_UNSET)
        rd_co_reset_comm(c);
}

/* CiA 305 fastscan: [0x51, IDNumber (4, LE), BitChecked, LSSSub, LSSNext] */
static void fastscan(rd_co *c, const uint8_t *d) {
    if (c->lss.configuring || !unconfigured(c))
        return;
    uint32_t id =
        (uint32_t)d[1] | ((uint32_t)d[2] << 8) | ((uint32_t)d[3] << 16) | ((uint32_t)d[4] << 24);
    uint8_t bit = d[5], sub = d[6], next = d[7];
    if ((bit > 31 && bit != 0x80) || sub > 3 || next > 3)
        return;
    if (bit == 0x80) { /* confirm: every unconfigured slave answers, the scan starts over */
        c->lss.fastscan_pos = 0;
        answer(c, CS_IDENTIFY_SLAVE, 0, 0);
        return;
    }
    if (c->lss.fastscan_pos != sub)
        return;
    uint32_t mask = 0xFFFFFFFFUL << bit;
    if ((lss_address(c, sub) ^ id) & mask)
        return;
    c->lss.fastscan_pos = next;
    if (bit == 0 && next < sub) { /* the whole address matched: this slave is the one */
        c->lss.configuring = 1;
        c->lss.selective = 0;
    }
    answer(c, CS_IDENTIFY_SLAVE, 0, 0);
}

static void store(rd_co *c) {
    if (rd_co_settings_protected(c)) {
        answer(c, CS_STORE, LSS_SPECIFIC, LSS_SPEC_LOCKED);
        return;
    }
    uint8_t e = rd_co_store_settings(c, c->lss.pending_node, c->lss.pending_bt);
    if (e)
        rd_co_emcy(c, RD_EMCY_HARDWARE, RD_ERR_EEPROM);
    answer(c, CS_STORE, e ? LSS_STORE_FAILED : LSS_OK, 0);
}

void rd_lss_rx(rd_co *c, const rd_can_frame *f) {
    if (f->rtr || f->dlc != 8)
        return;
    const uint8_t *d = f->data;
    uint8_t cs = d[0];
    rd_lss *l = &c->lss;
    if (cs == CS_SWITCH_GLOBAL) {
        if (d[1] == 1) {
            l->configuring = 1;
        } else if (d[1] == 0)
            to_waiting(c);
        return;
    }
    if (cs >= CS_SELECTIVE_VENDOR && cs <= CS_SELECTIVE_VENDOR + 3u) {
        uint8_t part = (uint8_t)(cs - CS_SELECTIVE_VENDOR);
        uint32_t v = (uint32_t)d[1] | ((uint32_t)d[2] << 8) | ((uint32_t)d[3] << 16) |
                     ((uint32_t)d[4] << 24);
        if (l->configuring || part != l->selective || v != lss_address(c, part)) {
            l->selective = 0;
            return;
        }
        l->selective = (uint8_t)(part + 1u);
        if (l->selective == 4) {
            l->selective = 0;
            l->configuring = 1;
            answer(c, CS_SELECTIVE_RESPONSE, 0, 0);
        }
        return;
    }
    if (cs == CS_FASTSCAN) {
        fastscan(c, d);
        return;
    }
    if (cs == CS_IDENTIFY_NON_CONFIGURED) {
        if (unconfigured(c))
            answer(c, CS_NON_CONFIGURED_SLAVE, 0, 0);
        return;
    }
    if (!l->configuring)
        return; /* the rest is for the slave in configuration state */
    switch (cs) {
    case CS_CONFIGURE_NODE_ID:
        if ((d[1] >= 1 && d[1] <= 127) || d[1] == RD_CO_NODE_UNSET) {
            l->pending_node = d[1];
            answer(c, cs, LSS_OK, 0);
        } else
            answer(c, cs, LSS_OUT_OF_RANGE, 0);
        break;
    case CS_CONFIGURE_BIT_TIMING:
        if (d[1] == 0 && rd_co_bitrate(d[2])) {
            l->pending_bt = d[2];
            answer(c, cs, LSS_OK, 0);
        } else
            answer(c, cs, LSS_OUT_OF_RANGE, 0);
        break;
    case CS_ACTIVATE_BIT_TIMING: { /* silent for the delay, switch, silent for the delay again */
        uint32_t delay_us = (uint32_t)(d[1] | (d[2] << 8)) * 1000u;
        l->switching = 1;
        l->switch_us = c->now_us + delay_us;
        l->resume_us = l->switch_us + delay_us;
        break;
    }
    case CS_STORE:
        store(c);
        break;
    case CS_INQUIRE_NODE_ID:
        answer(c, cs, c->node_id, 0);
        break;
    default:
        if (cs >= CS_INQUIRE_VENDOR && cs <= CS_INQUIRE_VENDOR + 3u)
            answer32(c, cs, lss_address(c, (uint8_t)(cs - CS_INQUIRE_VENDOR)));
        break;
    }
}

void rd_lss_poll(rd_co *c) {
    rd_lss *l = &c->lss;
    if (l->switching == 1 && (int32_t)(c->now_us - l->switch_us) >= 0) {
        c->bit_timing = l->pending_bt;
        if (c->port->can_config)
            c->port->can_config(c->port->ctx, rd_co_bitrate(c->bit_timing));
        l->switching = 2;
    }
    if (l->switching == 2 && (int32_t)(c->now_us - l->resume_us) >= 0)
        l->switching = 0;
}
