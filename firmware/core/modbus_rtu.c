/* modbus_rtu.c - Modbus RTU server: framing, CRC, counters, function codes (SPEC.md §8). */
#include "modbus_rtu.h"

#include "crc16.h"
#include "registers.h"

enum {
    FC_READ_HOLDING = 0x03,
    FC_READ_INPUT = 0x04,
    FC_WRITE_SINGLE = 0x06,
    FC_DIAGNOSTICS = 0x08,
    FC_WRITE_MULTIPLE = 0x10,
    FC_REPORT_SERVER_ID = 0x11,
    FC_MEI = 0x2B
};
/* conformity level 0x83: regular identification (the basic objects 0x00-0x02 and the optional
 * regular 0x04-0x05), stream and individual access (MODBUS Application Protocol v1.1b3 §6.21) */
enum { MEI_DEVICE_ID = 0x0E, DEVID_CONFORMITY = 0x83 };

static const char vendor_name[] = "ringdot";
static const char product_code[] = "beacon";
static const char product_name[] = "ringdot LED beacon";
static const char model_name[] = "ringdot-beacon";

static uint16_t be16(const uint8_t *p) {
    return (uint16_t)(((uint16_t)p[0] << 8) | p[1]);
}

static void put16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)(v >> 8);
    p[1] = (uint8_t)v;
}

void rd_mb_init(rd_mb *m, uint8_t address, uint32_t baud, const rd_mb_handler *h) {
    uint8_t *z = (uint8_t *)&m->cnt;
    for (uint16_t i = 0; i < sizeof m->cnt; i++)
        z[i] = 0;
    m->len = 0;
    m->crc = RD_CRC16_INIT;
    m->t_last = 0;
    m->gap = 0;
    m->address = address;
    m->listen_only = 0;
    if (baud == 0)
        baud = 19200u;
    m->t_char = (11000000ul + baud / 2u) / baud;
    if (baud <= 19200u) {
        m->t15 = (33000000ul + baud) / (2ul * baud); /* 1.5 * 11 bits */
        m->t35 = (77000000ul + baud) / (2ul * baud); /* 3.5 * 11 bits */
    } else {
        m->t15 = 750u;
        m->t35 = 1750u;
    }
    m->h = *h;
}

/* Time from the last byte to `t`, signed: a `t` before it (clocks read in different contexts)
 * counts as no time. */
static int32_t since_last(const rd_mb *m, uint32_t t) {
    int32_t d = (int32_t)(t - m->t_last);
    return d < 0 ? 0 : d;
}

uint8_t rd_mb_ended(const rd_mb *m, uint32_t now_us) {
    return (uint8_t)(m->len != 0 && (uint32_t)since_last(m, now_us) >= m->t_char + m->t35);
}

uint8_t rd_mb_ended_by(const rd_mb *m, uint32_t t_us) {
    return (uint8_t)(m->len != 0 && (uint32_t)since_last(m, t_us) >= m->t_char + m->t35);
}

void rd_mb_rx(rd_mb *m, uint8_t byte, uint32_t t_us) {
    if (m->len != 0 && (uint32_t)since_last(m, t_us) > m->t_char + m->t15)
        m->gap = 1; /* silence > t1.5 inside the frame */
    m->t_last = t_us;
    if (m->len < RD_MB_MAX_ADU) {
        m->buf[m->len] = byte;
        m->crc = rd_crc16_update(m->crc, byte);
    }
    if (m->len < 0xFFFFu)
        m->len++;
}

uint16_t rd_mb_end(rd_mb *m) {
    uint16_t len = m->len;
    uint8_t gap = m->gap;
    uint16_t crc = m->crc;
    m->len = 0;
    m->gap = 0;
    m->crc = RD_CRC16_INIT;
    if (len == 0)
        return 0;
    if (len > RD_MB_MAX_ADU) {
        m->cnt.bus_char_overrun++;
        return 0;
    }
    if (gap) {
        m->cnt.frame_gap++;
        return 0;
    }
    if (len < 4 || crc != 0) {
        m->cnt.bus_comm_error++;
        return 0;
    }
    return rd_mb_process(m, len);
}

/* Turn the request in buf into exception response `code`; returns its length without CRC. */
static uint16_t exception(rd_mb *m, uint8_t code) {
    m->buf[1] |= 0x80u;
    m->buf[2] = code;
    m->cnt.bus_exception++;
    return 3;
}

static uint16_t fc_read(rd_mb *m, uint16_t dlen) {
    uint8_t table = m->buf[1] == FC_READ_HOLDING ? RD_MB_HOLDING : RD_MB_INPUT;
    if (dlen != 4)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint16_t addr = be16(&m->buf[2]);
    uint16_t n = be16(&m->buf[4]);
    if (n < 1 || n > RD_MB_MAX_READ)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    if ((uint32_t)addr + n > 0x10000ul)
        return exception(m, RD_MB_EX_ILLEGAL_ADDRESS);
    uint8_t e = m->h.read(m->h.ctx, table, addr, n, &m->buf[3]);
    if (e)
        return exception(m, e);
    m->buf[2] = (uint8_t)(2u * n);
    return (uint16_t)(3u + 2u * n);
}

static uint16_t fc_write_single(rd_mb *m, uint16_t dlen) {
    if (dlen != 4)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint8_t e = m->h.write(m->h.ctx, be16(&m->buf[2]), 1, &m->buf[4]);
    if (e)
        return exception(m, e);
    return 6; /* echo of the request */
}

static uint16_t fc_write_multiple(rd_mb *m, uint16_t dlen) {
    if (dlen < 5)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint16_t addr = be16(&m->buf[2]);
    uint16_t n = be16(&m->buf[4]);
    uint8_t bytes = m->buf[6];
    if (n < 1 || n > RD_MB_MAX_WRITE || bytes != 2u * n || dlen != 5u + bytes)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    if ((uint32_t)addr + n > 0x10000ul)
        return exception(m, RD_MB_EX_ILLEGAL_ADDRESS);
    uint8_t e = m->h.write(m->h.ctx, addr, n, &m->buf[7]);
    if (e)
        return exception(m, e);
    return 6; /* address, FC, start, quantity */
}

static uint16_t counter_value(const rd_mb *m, uint16_t sub) {
    const uint16_t *c = &m->cnt.bus_message; /* the eight counters are in FC 08 order */
    return c[sub - 0x0Bu];
}

static void clear_counters(rd_mb *m) {
    uint8_t *z = (uint8_t *)&m->cnt;
    for (uint16_t i = 0; i < sizeof m->cnt; i++)
        z[i] = 0;
}

/* FC 08. Returns the response length, or 0 for no response. */
static uint16_t fc_diagnostics(rd_mb *m, uint16_t dlen) {
    if (dlen < 2)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint16_t sub = be16(&m->buf[2]);
    if (sub == 0x00)
        return (uint16_t)(2u + dlen); /* return query data: echo */
    if (sub != 0x01 && sub != 0x04 && sub != 0x0A && (sub < 0x0B || sub > 0x12))
        return exception(m, RD_MB_EX_ILLEGAL_FUNCTION);
    if (dlen != 4)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint16_t data = be16(&m->buf[4]);
    if (data != 0 && !(sub == 0x01 && data == 0xFF00u))
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    switch (sub) {
    case 0x01: { /* restart communications: leave listen-only, clear counters */
        uint8_t was_listening = m->listen_only;
        m->listen_only = 0;
        clear_counters(m);
        return was_listening ? 0 : 6;
    }
    case 0x04: /* force listen-only mode: no response */
        m->listen_only = 1;
        return 0;
    case 0x0A:
        clear_counters(m);
        return 6;
    default:
        put16(&m->buf[4], counter_value(m, sub));
        return 6;
    }
}

static uint16_t put_text(uint8_t *p, const char *s) {
    uint16_t n = 0;
    while (s[n])
        p[n] = (uint8_t)s[n], n++;
    return n;
}

/* "major.minor" in decimal */
static uint16_t put_version(uint8_t *p) {
    uint8_t n = 0;
    uint8_t v[2] = {RD_FW_VERSION_MAJOR, RD_FW_VERSION_MINOR};
    for (uint8_t k = 0; k < 2; k++) {
        if (k)
            p[n++] = '.';
        if (v[k] >= 100)
            p[n++] = (uint8_t)('0' + v[k] / 100);
        if (v[k] >= 10)
            p[n++] = (uint8_t)('0' + (v[k] / 10) % 10);
        p[n++] = (uint8_t)('0' + v[k] % 10);
    }
    return n;
}

static uint16_t fc_report_server_id(rd_mb *m, uint16_t dlen) {
    if (dlen != 0)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint8_t *p = &m->buf[3];
    uint16_t n = 0;
    p[n++] = RD_MB_SERVER_ID;
    p[n++] = 0xFF; /* run indicator: on */
    n += put_text(p + n, "ringdot beacon ");
    n += put_version(p + n);
    m->buf[2] = (uint8_t)n;
    return (uint16_t)(3u + n);
}

/* Device identification objects; id 3 (VendorUrl) is not provided. */
static uint8_t devid_exists(uint8_t id) {
    return (uint8_t)(id <= 0x02 || id == 0x04 || id == 0x05);
}

static uint16_t devid_put(uint8_t *p, uint8_t id) {
    uint16_t n;
    p[0] = id;
    switch (id) {
    case 0x00:
        n = put_text(p + 2, vendor_name);
        break;
    case 0x01:
        n = put_text(p + 2, product_code);
        break;
    case 0x02:
        n = put_version(p + 2);
        break;
    case 0x04:
        n = put_text(p + 2, product_name);
        break;
    default:
        n = put_text(p + 2, model_name);
        break;
    }
    p[1] = (uint8_t)n;
    return (uint16_t)(2u + n);
}

static uint16_t fc_device_id(rd_mb *m, uint16_t dlen) {
    if (dlen < 1)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    if (m->buf[2] != MEI_DEVICE_ID)
        return exception(m, RD_MB_EX_ILLEGAL_FUNCTION);
    if (dlen != 3)
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    uint8_t code = m->buf[3];
    uint8_t id = m->buf[4];
    uint8_t last;
    if (code == 0x01)
        last = 0x02;
    else if (code == 0x02 || code == 0x03)
        last = 0x05; /* 03 (extended) is answered at this device's level: regular (§6.21) */
    else if (code == 0x04)
        last = id;
    else
        return exception(m, RD_MB_EX_ILLEGAL_VALUE);
    if (code == 0x04 && !devid_exists(id))
        return exception(m, RD_MB_EX_ILLEGAL_ADDRESS);
    if (code != 0x04 && (id > last || !devid_exists(id)))
        id = 0; /* unknown start object: restart the stream at 0 */
    uint8_t *p = &m->buf[2];
    p[2] = DEVID_CONFORMITY;
    p[3] = 0x00; /* more follows: no */
    p[4] = 0x00; /* next object id */
    uint16_t n = 6, count = 0;
    for (uint8_t k = id; k <= last; k++) {
        if (devid_exists(k)) {
            n += devid_put(p + n, k);
            count++;
        }
    }
    p[5] = (uint8_t)count;
    return (uint16_t)(2u + n);
}

static uint16_t fc_user(rd_mb *m, uint16_t dlen) {
    if (!m->h.user)
        return exception(m, RD_MB_EX_ILLEGAL_FUNCTION);
    uint16_t r = m->h.user(m->h.ctx, &m->buf[1], dlen);
    if (r & 0x8000u)
        return exception(m, (uint8_t)r);
    return r ? (uint16_t)(1u + r) : 0;
}

uint16_t rd_mb_process(rd_mb *m, uint16_t len) {
    if (len < 4 || len > RD_MB_MAX_ADU)
        return 0;
    m->cnt.bus_message++;
    uint8_t addr = m->buf[0];
    if (addr != 0 && addr != m->address)
        return 0;
    m->cnt.server_message++;
    uint8_t fc = m->buf[1];
    uint16_t dlen = (uint16_t)(len - 4u); /* PDU data after the function code */
    uint16_t out;
    if (fc & 0x80u) { /* an exception answer, never a request: answering it would make beacons
                       * that share an address answer each other without end */
        m->cnt.server_no_response++;
        return 0;
    }
    if (m->listen_only) {
        if (addr != 0 && fc == FC_DIAGNOSTICS && dlen == 4 && be16(&m->buf[2]) == 0x01)
            (void)fc_diagnostics(m, dlen);
        m->cnt.server_no_response++;
        return 0;
    }
    if (addr == 0) { /* broadcast: counted, never acted on, never answered (SPEC §8.7) */
        m->cnt.server_no_response++;
        return 0;
    }
    switch (fc) {
    case FC_READ_HOLDING:
    case FC_READ_INPUT:
        out = fc_read(m, dlen);
        break;
    case FC_WRITE_SINGLE:
        out = fc_write_single(m, dlen);
        break;
    case FC_WRITE_MULTIPLE:
        out = fc_write_multiple(m, dlen);
        break;
    case FC_DIAGNOSTICS:
        out = fc_diagnostics(m, dlen);
        break;
    case FC_REPORT_SERVER_ID:
        out = fc_report_server_id(m, dlen);
        break;
    case FC_MEI:
        out = fc_device_id(m, dlen);
        break;
    case RD_MB_FC_RINGDOT:
        out = fc_user(m, dlen);
        break;
    default:
        out = exception(m, RD_MB_EX_ILLEGAL_FUNCTION);
        break;
    }
    if (out == 0) {
        m->cnt.server_no_response++;
        return 0;
    }
    uint16_t crc = rd_crc16(m->buf, out);
    m->buf[out] = (uint8_t)crc;
    m->buf[out + 1u] = (uint8_t)(crc >> 8);
    return (uint16_t)(out + 2u);
}
