/* canopen_sdo.c - SDO server: expedited and segmented download and upload (CiA 301 §7.2.4).
 *
 * Requests are 8-byte frames on 0x600 + node-ID, answers go to 0x580 + node-ID. A frame with
 * another length or a remote frame is not an SDO request and is ignored. One transfer at a time:
 * a new initiate request ends the one in progress. A segmented transfer idle for
 * RD_CO_SDO_TIMEOUT_MS is aborted (0x05040000). Block transfer is not supported (0x05040001).
 */
#include "canopen.h"

enum { SDO_IDLE = 0, SDO_DOWNLOAD = 1, SDO_UPLOAD = 2 };

static void reply(rd_co *c, const uint8_t d[8]) {
    rd_co_send(c, (uint16_t)(RD_CO_COB_SDO_TX + c->node_id), d, 8);
}

static void sdo_abort(rd_co *c, uint16_t index, uint8_t sub, uint32_t code) {
    uint8_t d[8] = {
        0x80,          (uint8_t)index,       (uint8_t)(index >> 8), sub,
        (uint8_t)code, (uint8_t)(code >> 8), (uint8_t)(code >> 16), (uint8_t)(code >> 24)};
    c->sdo.state = SDO_IDLE;
    reply(c, d);
}

/* Finds index:sub with the access `need` (RD_OD_RO or RD_OD_WO); 0 or the abort code. */
static uint32_t lookup(uint16_t index, uint8_t sub, uint8_t need, rd_od_entry *e) {
    uint8_t r = rd_od_find(index, sub, e);
    if (r == RD_OD_NO_OBJECT)
        return RD_SDO_ABORT_NO_OBJECT;
    if (r == RD_OD_NO_SUB)
        return RD_SDO_ABORT_NO_SUB;
    if (!(e->access & need))
        return need == RD_OD_WO ? RD_SDO_ABORT_READ_ONLY : RD_SDO_ABORT_WRITE_ONLY;
    return 0;
}

static void confirm(rd_co *c, uint8_t cs, uint16_t index, uint8_t sub) {
    uint8_t d[8] = {cs, (uint8_t)index, (uint8_t)(index >> 8), sub, 0, 0, 0, 0};
    reply(c, d);
}

/* Writes the collected value; answers with `ok_reply` (segment confirm) or the abort. */
static void finish_download(rd_co *c, const uint8_t *data, uint8_t len, const uint8_t ok[8]) {
    rd_sdo *s = &c->sdo;
    rd_od_entry e;
    uint32_t code = lookup(s->index, s->sub, RD_OD_WO, &e);
    if (!code && len != e.size)
        code = RD_SDO_ABORT_LENGTH;
    if (!code)
        code = rd_co_write_object(c, &e, data, len);
    s->state = SDO_IDLE;
    if (code)
        sdo_abort(c, s->index, s->sub, code);
    else
        reply(c, ok);
}

static void initiate_download(rd_co *c, const uint8_t *d) {
    rd_sdo *s = &c->sdo;
    rd_od_entry e;
    s->state = SDO_IDLE;
    s->index = (uint16_t)(d[1] | (d[2] << 8));
    s->sub = d[3];
    uint32_t code = lookup(s->index, s->sub, RD_OD_WO, &e);
    if (code) {
        sdo_abort(c, s->index, s->sub, code);
        return;
    }
    uint8_t expedited = (uint8_t)(d[0] & 0x02u), sized = (uint8_t)(d[0] & 0x01u);
    if (expedited) {
        uint8_t n =
            sized ? (uint8_t)(4u - ((d[0] >> 2) & 3u)) : (uint8_t)(e.size <= 4 ? e.size : 0);
        uint8_t ok[8] = {0x60, d[1], d[2], d[3], 0, 0, 0, 0};
        if (n == 0) {
            sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_LENGTH);
            return;
        }
        finish_download(c, d + 4, n, ok);
        return;
    }
    uint32_t size = sized ? (uint32_t)d[4] | ((uint32_t)d[5] << 8) | ((uint32_t)d[6] << 16) |
                                ((uint32_t)d[7] << 24)
                          : 0;
    if (sized && size != e.size) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_LENGTH);
        return;
    }
    s->state = SDO_DOWNLOAD;
    s->toggle = 0;
    s->len = 0;
    s->pos = 0; /* a download started while an upload was segmenting drops its position too */
    s->want = (uint8_t)size;
    s->last_us = c->now_us;
    confirm(c, 0x60, s->index, s->sub);
}

static void download_segment(rd_co *c, const uint8_t *d) {
    rd_sdo *s = &c->sdo;
    if (s->state != SDO_DOWNLOAD) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_COMMAND);
        return;
    }
    uint8_t t = (uint8_t)((d[0] >> 4) & 1u);
    if (t != s->toggle) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_TOGGLE);
        return;
    }
    uint8_t n = (uint8_t)(7u - ((d[0] >> 1) & 7u));
    if ((uint16_t)s->len + n > sizeof s->buf) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_LENGTH);
        return;
    }
    for (uint8_t i = 0; i < n; i++)
        s->buf[s->len++] = d[1 + i];
    s->last_us = c->now_us;
    s->toggle ^= 1u;
    uint8_t ok[8] = {(uint8_t)(0x20u | (t << 4)), 0, 0, 0, 0, 0, 0, 0};
    if (!(d[0] & 0x01u)) {
        reply(c, ok);
        return;
    }
    if (s->want && s->len != s->want) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_LENGTH);
        return;
    }
    finish_download(c, s->buf, s->len, ok);
}

static void initiate_upload(rd_co *c, const uint8_t *d) {
    rd_sdo *s = &c->sdo;
    rd_od_entry e;
    s->state = SDO_IDLE;
    s->index = (uint16_t)(d[1] | (d[2] << 8));
    s->sub = d[3];
    uint32_t code = lookup(s->index, s->sub, RD_OD_RO, &e);
    uint8_t len = 0;
    if (!code)
        code = rd_co_read_object(c, &e, s->buf, &len);
    if (code) {
        sdo_abort(c, s->index, s->sub, code);
        return;
    }
    uint8_t r[8] = {0, d[1], d[2], d[3], 0, 0, 0, 0};
    if (len <= 4 && len > 0) {
        r[0] = (uint8_t)(0x43u | ((4u - len) << 2));
        for (uint8_t i = 0; i < len; i++)
            r[4 + i] = s->buf[i];
    } else {
        r[0] = 0x41;
        r[4] = len;
        s->state = SDO_UPLOAD;
        s->toggle = 0;
        s->len = len;
        s->pos = 0;
        s->last_us = c->now_us;
    }
    reply(c, r);
}

static void upload_segment(rd_co *c, const uint8_t *d) {
    rd_sdo *s = &c->sdo;
    if (s->state != SDO_UPLOAD) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_COMMAND);
        return;
    }
    uint8_t t = (uint8_t)((d[0] >> 4) & 1u);
    if (t != s->toggle) {
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_TOGGLE);
        return;
    }
    uint8_t n = (uint8_t)(s->len - s->pos);
    if (n > 7)
        n = 7;
    uint8_t last = (uint8_t)(s->pos + n == s->len);
    uint8_t r[8] = {(uint8_t)((t << 4) | ((7u - n) << 1) | last), 0, 0, 0, 0, 0, 0, 0};
    for (uint8_t i = 0; i < n; i++)
        r[1 + i] = s->buf[s->pos + i];
    s->pos = (uint8_t)(s->pos + n);
    s->toggle ^= 1u;
    s->last_us = c->now_us;
    if (last)
        s->state = SDO_IDLE;
    reply(c, r);
}

void rd_sdo_rx(rd_co *c, const rd_can_frame *f) {
    if (f->rtr || f->dlc != 8)
        return;
    const uint8_t *d = f->data;
    switch (d[0] >> 5) {
    case 0:
        download_segment(c, d);
        break;
    case 1:
        initiate_download(c, d);
        break;
    case 2:
        initiate_upload(c, d);
        break;
    case 3:
        upload_segment(c, d);
        break;
    case 4: /* abort from the client: no answer */
        c->sdo.state = SDO_IDLE;
        break;
    default: /* 5, 6 block upload/download, 7 */
        sdo_abort(c, (uint16_t)(d[1] | (d[2] << 8)), d[3], RD_SDO_ABORT_COMMAND);
        break;
    }
}

void rd_sdo_poll(rd_co *c) {
    rd_sdo *s = &c->sdo;
    if (s->state != SDO_IDLE &&
        (uint32_t)(c->now_us - s->last_us) >= (uint32_t)RD_CO_SDO_TIMEOUT_MS * 1000u)
        sdo_abort(c, s->index, s->sub, RD_SDO_ABORT_TIMEOUT);
}
