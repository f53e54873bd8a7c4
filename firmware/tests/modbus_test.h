/* modbus_test.h - helpers for the commissioning unit tests (host build): checks, an in-memory port
 * (EEPROM with write counting and power-cut injection, captured UART frames) and frame builders.
 */
#ifndef RD_MODBUS_TEST_H
#define RD_MODBUS_TEST_H

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commission.h"
#include "crc16.h"

static int mt_failures;

#define MT_CHECK(cond)                                                                             \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);               \
            mt_failures++;                                                                         \
        }                                                                                          \
    } while (0)

#define MT_EQ(a, b)                                                                                \
    do {                                                                                           \
        uint64_t a_ = (uint64_t)(a), b_ = (uint64_t)(b);                                           \
        if (a_ != b_) {                                                                            \
            fprintf(stderr, "%s:%d: %s == %" PRIu64 ", expected %s == %" PRIu64 "\n", __FILE__,    \
                    __LINE__, #a, a_, #b, b_);                                                     \
            mt_failures++;                                                                         \
        }                                                                                          \
    } while (0)

#define MT_DONE(name)                                                                              \
    do {                                                                                           \
        if (mt_failures) {                                                                         \
            fprintf(stderr, "%s: %d check(s) failed\n", name, mt_failures);                        \
            return 1;                                                                              \
        }                                                                                          \
        printf("%s: ok\n", name);                                                                  \
        return 0;                                                                                  \
    } while (0)

/* xorshift64* so failures reproduce */
static uint64_t mt_rng = 0x9E3779B97F4A7C15ull;
static inline uint32_t mt_rand(void) {
    mt_rng ^= mt_rng >> 12;
    mt_rng ^= mt_rng << 25;
    mt_rng ^= mt_rng >> 27;
    return (uint32_t)((mt_rng * 2685821657736338717ull) >> 32);
}

/* ---- in-memory port ---- */
typedef struct mt_port {
    rd_port port;
    uint8_t eeprom[1024];
    uint32_t writes;    /* eeprom_write calls so far */
    uint32_t cut_after; /* power is lost after this many writes (0: never) */
    int torn;           /* -1: the cut write completes; else the cut write leaves this byte value */
    uint8_t dead;       /* power lost: writes ignored */
    uint8_t tx[4096];   /* all frames sent, concatenated */
    uint16_t tx_len;
    uint16_t tx_frames;
    uint16_t last_len; /* length of the last frame sent */
    uint32_t baud;
    uint8_t parity;
    int osccal; /* last value set, -1 none */
    int reboots;
} mt_port;

static uint8_t mt_eeprom_read(void *ctx, uint16_t addr) {
    mt_port *p = (mt_port *)ctx;
    return addr < sizeof p->eeprom ? p->eeprom[addr] : 0xFF;
}

static void mt_eeprom_write(void *ctx, uint16_t addr, uint8_t v) {
    mt_port *p = (mt_port *)ctx;
    if (p->dead || addr >= sizeof p->eeprom)
        return;
    p->writes++;
    if (p->cut_after && p->writes >= p->cut_after) {
        p->dead = 1;
        if (p->torn >= 0) {
            p->eeprom[addr] = (uint8_t)p->torn;
            return;
        }
    }
    p->eeprom[addr] = v;
}

static void mt_uart_send(void *ctx, const uint8_t *data, uint16_t len) {
    mt_port *p = (mt_port *)ctx;
    if (p->tx_len + len <= sizeof p->tx) {
        memcpy(p->tx + p->tx_len, data, len);
        p->tx_len = (uint16_t)(p->tx_len + len);
    }
    p->last_len = len;
    p->tx_frames++;
}

static void mt_uart_config(void *ctx, uint32_t baud, uint8_t parity) {
    mt_port *p = (mt_port *)ctx;
    p->baud = baud;
    p->parity = parity;
}

static void mt_set_osccal(void *ctx, uint8_t v) {
    ((mt_port *)ctx)->osccal = v;
}

static void mt_reboot(void *ctx) {
    ((mt_port *)ctx)->reboots++;
}

static inline void mt_port_init(mt_port *p) {
    memset(p, 0, sizeof *p);
    memset(p->eeprom, 0xFF, sizeof p->eeprom);
    p->torn = -1;
    p->osccal = -1;
    p->port.ctx = p;
    p->port.eeprom_size = sizeof p->eeprom;
    p->port.eeprom_read = mt_eeprom_read;
    p->port.eeprom_write = mt_eeprom_write;
    p->port.uart_send = mt_uart_send;
    p->port.uart_config = mt_uart_config;
    p->port.set_osccal = mt_set_osccal;
    p->port.reboot = mt_reboot;
}

/* ---- frames ---- */
/* Append the CRC (low byte first) to f[0..n-1]; returns n + 2. */
static inline uint16_t mt_crc(uint8_t *f, uint16_t n) {
    uint16_t c = rd_crc16(f, n);
    f[n] = (uint8_t)c;
    f[n + 1] = (uint8_t)(c >> 8);
    return (uint16_t)(n + 2);
}

/* A beacon under test with its clock (µs). */
typedef struct mt_bench {
    mt_port p;
    rd_config live;
    rd_comm c;
    uint32_t now;
    uint8_t events; /* OR of everything rd_comm_poll returned */
} mt_bench;

static inline void mt_boot(mt_bench *b) {
    rd_comm_init(&b->c, &b->p.port, &b->live);
    b->p.tx_len = 0;
    b->p.tx_frames = 0;
    b->events = 0;
}

static inline void mt_bench_init(mt_bench *b) {
    mt_port_init(&b->p);
    b->now = 1000;
    mt_boot(b);
    b->events |= rd_comm_poll(&b->c, b->now);
}

static inline void mt_poll(mt_bench *b, uint32_t dt_us) {
    b->now += dt_us;
    b->events |= rd_comm_poll(&b->c, b->now);
}

/* Send bytes at full line speed (one character time apart), then wait for the end of the frame
 * (one character + t3.5 of silence) and 1 ms more, polling every 100 us: 5 ms at 19200 Bd.
 * Returns the length of the response (0: none); the response is at b->p.tx (tx is reset first). */
static inline uint16_t mt_xfer(mt_bench *b, const uint8_t *f, uint16_t n) {
    b->p.tx_len = 0;
    uint16_t frames = b->p.tx_frames;
    for (uint16_t i = 0; i < n; i++) {
        b->now += b->c.mb.t_char;
        rd_comm_rx(&b->c, f[i], b->now);
    }
    uint32_t polls = (b->c.mb.t_char + b->c.mb.t35 + 1000u) / 100u;
    for (uint32_t k = 0; k < (polls > 50u ? polls : 50u); k++)
        mt_poll(b, 100);
    return b->p.tx_frames != frames ? b->p.tx_len : 0;
}

/* Request with CRC appended: f has room for n + 2 bytes. */
static inline uint16_t mt_req(mt_bench *b, uint8_t *f, uint16_t n) {
    return mt_xfer(b, f, mt_crc(f, n));
}

static inline uint16_t mt_be16(const uint8_t *p) {
    return (uint16_t)((p[0] << 8) | p[1]);
}

/* FC 03/04 read of one register; returns the value or -exception (-1000 for no response). */
static inline long mt_read(mt_bench *b, uint8_t slave, uint8_t fc, uint16_t addr) {
    uint8_t f[8] = {slave, fc, (uint8_t)(addr >> 8), (uint8_t)addr, 0, 1};
    uint16_t n = mt_req(b, f, 6);
    if (n == 0)
        return -1000;
    if (b->p.tx[1] & 0x80)
        return -(long)b->p.tx[2];
    return mt_be16(&b->p.tx[3]);
}

/* FC 06 write; returns 0, -exception, or -1000 for no response. */
static inline long mt_write(mt_bench *b, uint8_t slave, uint16_t addr, uint16_t v) {
    uint8_t f[8] = {slave, 6, (uint8_t)(addr >> 8), (uint8_t)addr, (uint8_t)(v >> 8), (uint8_t)v};
    uint16_t n = mt_req(b, f, 6);
    if (n == 0)
        return -1000;
    if (b->p.tx[1] & 0x80)
        return -(long)b->p.tx[2];
    return 0;
}

/* FC 16 write of n words; returns 0, -exception, or -1000. */
static inline long mt_write_many(mt_bench *b, uint8_t slave, uint16_t addr, const uint16_t *w,
                                 uint16_t n) {
    uint8_t f[300];
    f[0] = slave;
    f[1] = 16;
    f[2] = (uint8_t)(addr >> 8);
    f[3] = (uint8_t)addr;
    f[4] = (uint8_t)(n >> 8);
    f[5] = (uint8_t)n;
    f[6] = (uint8_t)(2 * n);
    for (uint16_t i = 0; i < n; i++) {
        f[7 + 2 * i] = (uint8_t)(w[i] >> 8);
        f[8 + 2 * i] = (uint8_t)w[i];
    }
    uint16_t r = mt_req(b, f, (uint16_t)(7 + 2 * n));
    if (r == 0)
        return -1000;
    if (b->p.tx[1] & 0x80)
        return -(long)b->p.tx[2];
    return 0;
}

/* Response equals the given bytes followed by their CRC. */
static inline int mt_response_is(const mt_bench *b, const uint8_t *exp, uint16_t n) {
    uint8_t e[300];
    memcpy(e, exp, n);
    n = mt_crc(e, n);
    return b->p.tx_len == n && memcmp(b->p.tx, e, n) == 0;
}

#endif
