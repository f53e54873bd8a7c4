/* canopen_test.c - the CANopen node of the CAN variant (canopen.h): NMT, heartbeat, EMCY, SDO
 * (expedited, segmented, exact abort codes, malformed frames), LSS (global/selective switch,
 * configure, store, inquire, fastscan of several nodes on one bus) and the credentials objects.
 * Host build with RD_BUS_CAN (libringdot_core_can.a).
 */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "app.h"
#include "canopen.h"
#include "serial_ops.h"
#include "siphash.h"

static int failures;
#define CHECK(c)                                                                                   \
    do {                                                                                           \
        if (!(c)) {                                                                                \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #c);                  \
            failures++;                                                                            \
        }                                                                                          \
    } while (0)
#define EQ(a, b)                                                                                   \
    do {                                                                                           \
        uint64_t a_ = (uint64_t)(a), b_ = (uint64_t)(b);                                           \
        if (a_ != b_) {                                                                            \
            fprintf(stderr, "%s:%d: %s == 0x%" PRIx64 ", expected 0x%" PRIx64 "\n", __FILE__,      \
                    __LINE__, #a, a_, b_);                                                         \
            failures++;                                                                            \
        }                                                                                          \
    } while (0)

#define MAX_TX 64

/* One node on an in-memory port; frames it sends are captured. */
typedef struct node {
    rd_port port;
    rd_co co;
    rd_config live;
    uint8_t eeprom[1024];
    rd_can_frame tx[MAX_TX];
    int ntx;
    uint32_t bitrate;
    uint32_t now_us;
} node;

static uint8_t ee_read(void *ctx, uint16_t a) {
    return ((node *)ctx)->eeprom[a];
}
static void ee_write(void *ctx, uint16_t a, uint8_t v) {
    ((node *)ctx)->eeprom[a] = v;
}
static void can_send(void *ctx, const rd_can_frame *f) {
    node *n = (node *)ctx;
    if (n->ntx < MAX_TX)
        n->tx[n->ntx++] = *f;
}
static void can_config(void *ctx, uint32_t bitrate) {
    ((node *)ctx)->bitrate = bitrate;
}

static void boot(node *n) {
    n->port.ctx = n;
    n->port.eeprom_size = 1024;
    n->port.eeprom_read = ee_read;
    n->port.eeprom_write = ee_write;
    n->port.can_send = can_send;
    n->port.can_config = can_config;
    n->ntx = 0;
    rd_co_init(&n->co, &n->port, &n->live);
    rd_co_poll(&n->co, n->now_us);
}

static void fresh(node *n, uint64_t serial) {
    memset(n, 0, sizeof *n);
    memset(n->eeprom, 0xFF, sizeof n->eeprom);
    for (int i = 0; i < 8; i++) /* where the flasher writes it, big endian */
        n->eeprom[RD_CRED_SERIAL_EEPROM + i] = (uint8_t)(serial >> (56 - 8 * i));
    boot(n);
}

static void poll_at(node *n, uint32_t us) {
    n->now_us = us;
    rd_co_poll(&n->co, us);
}

static void rx(node *n, uint16_t id, uint8_t dlc, const uint8_t *d) {
    rd_can_frame f = {id, dlc, 0, {0}};
    memcpy(f.data, d, dlc);
    n->ntx = 0;
    rd_co_rx(&n->co, &f);
}

static void rx8(node *n, uint16_t id, uint8_t b0, uint8_t b1, uint8_t b2, uint8_t b3, uint32_t v) {
    uint8_t d[8] = {
        b0, b1, b2, b3, (uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    rx(n, id, 8, d);
}

static uint32_t le32(const uint8_t *p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* ---- SDO client ---- */
static uint16_t sdo_rx_id(const node *n) {
    return (uint16_t)(0x600 + n->co.node_id);
}

/* Abort code of the one answer, 0 if it is no abort, 0xFFFFFFFF if no single answer */
static uint32_t abort_code(const node *n) {
    if (n->ntx != 1 || n->tx[0].id != 0x580 + n->co.node_id)
        return 0xFFFFFFFFu;
    return n->tx[0].data[0] == 0x80 ? le32(n->tx[0].data + 4) : 0;
}

static uint32_t sdo_write(node *n, uint16_t idx, uint8_t sub, const uint8_t *v, uint8_t len) {
    if (len <= 4) {
        uint8_t d[8] = {(uint8_t)(0x23 | ((4 - len) << 2)), (uint8_t)idx, (uint8_t)(idx >> 8), sub};
        memcpy(d + 4, v, len);
        rx(n, sdo_rx_id(n), 8, d);
        return abort_code(n);
    }
    rx8(n, sdo_rx_id(n), 0x21, (uint8_t)idx, (uint8_t)(idx >> 8), sub, len);
    uint32_t a = abort_code(n);
    if (a)
        return a;
    uint8_t t = 0, pos = 0;
    while (pos < len) {
        uint8_t k = (uint8_t)(len - pos > 7 ? 7 : len - pos), last = pos + k == len;
        uint8_t d[8] = {(uint8_t)((t << 4) | ((7 - k) << 1) | last)};
        memcpy(d + 1, v + pos, k);
        rx(n, sdo_rx_id(n), 8, d);
        a = abort_code(n);
        if (a)
            return a;
        EQ(n->tx[0].data[0], 0x20 | (t << 4));
        pos = (uint8_t)(pos + k);
        t ^= 1;
    }
    return 0;
}

static uint32_t sdo_write_u(node *n, uint16_t idx, uint8_t sub, uint64_t v, uint8_t len) {
    uint8_t b[8];
    for (int i = 0; i < 8; i++)
        b[i] = (uint8_t)(v >> (8 * i));
    return sdo_write(n, idx, sub, b, len);
}

/* Upload into out (returns abort code or 0; *len bytes) */
static uint32_t sdo_read(node *n, uint16_t idx, uint8_t sub, uint8_t *out, uint8_t *len) {
    rx8(n, sdo_rx_id(n), 0x40, (uint8_t)idx, (uint8_t)(idx >> 8), sub, 0);
    uint32_t a = abort_code(n);
    if (a)
        return a;
    const uint8_t *d = n->tx[0].data;
    if (d[0] & 0x02) {
        *len = (uint8_t)(4 - ((d[0] >> 2) & 3));
        memcpy(out, d + 4, *len);
        return 0;
    }
    uint32_t size = le32(d + 4);
    uint8_t t = 0, pos = 0;
    for (;;) {
        uint8_t q[8] = {(uint8_t)(0x60 | (t << 4))};
        rx(n, sdo_rx_id(n), 8, q);
        a = abort_code(n);
        if (a)
            return a;
        d = n->tx[0].data;
        EQ((d[0] >> 4) & 1, t);
        uint8_t k = (uint8_t)(7 - ((d[0] >> 1) & 7));
        memcpy(out + pos, d + 1, k);
        pos = (uint8_t)(pos + k);
        t ^= 1;
        if (d[0] & 1)
            break;
    }
    EQ(pos, size);
    *len = pos;
    return 0;
}

static uint64_t sdo_read_u(node *n, uint16_t idx, uint8_t sub) {
    uint8_t b[32], len = 0;
    uint32_t a = sdo_read(n, idx, sub, b, &len);
    EQ(a, 0);
    uint64_t v = 0;
    for (int i = len - 1; i >= 0; i--)
        v = (v << 8) | b[i];
    return v;
}

/* ---- LSS master ---- */
static void lss(node *n, uint8_t cs, uint8_t b1, uint8_t b2, uint32_t v) {
    uint8_t d[8] = {cs, b1, b2, 0, 0, 0, 0, 0};
    if (cs >= 0x40 && cs <= 0x43) {
        d[1] = (uint8_t)v;
        d[2] = (uint8_t)(v >> 8);
        d[3] = (uint8_t)(v >> 16);
        d[4] = (uint8_t)(v >> 24);
    }
    rx(n, 0x7E5, 8, d);
}

static int lss_answer(const node *n, uint8_t cs) {
    return n->ntx == 1 && n->tx[0].id == 0x7E4 && n->tx[0].data[0] == cs;
}

/* Commissions node n as `id` (global switch, configure, store, back to waiting). */
static void assign(node *n, uint8_t id) {
    lss(n, 0x04, 1, 0, 0);
    lss(n, 0x11, id, 0, 0);
    CHECK(lss_answer(n, 0x11) && n->tx[0].data[1] == 0);
    lss(n, 0x17, 0, 0, 0);
    CHECK(lss_answer(n, 0x17) && n->tx[0].data[1] == 0);
    lss(n, 0x04, 0, 0, 0);
}

static void unlock_factory(node *n) {
    EQ(sdo_write_u(n, 0x2100, 0, RD_UNLOCK_KEY, 2), 0);
}

/* ---------------------------------------------------------------------------------------------- */

static void test_unconfigured_boot_and_lss(void) {
    node n;
    fresh(&n, 0x5244000012345678ull);
    EQ(n.ntx, 0); /* no node-ID: no boot-up, no heartbeat */
    EQ(n.co.nmt, RD_NMT_BOOT);
    EQ(n.bitrate, 250000);
    poll_at(&n, 3000000);
    EQ(n.ntx, 0);
    rx8(&n, 0x600 + 0xFF, 0x40, 0x00, 0x10, 0, 0);
    EQ(n.ntx, 0);
    lss(&n, 0x5E, 0, 0, 0); /* inquire only in configuration state */
    EQ(n.ntx, 0);
    lss(&n, 0x4C, 0, 0, 0);
    CHECK(lss_answer(&n, 0x50));
    lss(&n, 0x04, 1, 0, 0);
    EQ(n.ntx, 0);
    lss(&n, 0x5E, 0, 0, 0);
    CHECK(lss_answer(&n, 0x5E) && n.tx[0].data[1] == 0xFF);
    const uint32_t want[4] = {RD_CO_VENDOR_ID, RD_CO_PRODUCT_CODE, RD_CO_REVISION, 0x12345678u};
    for (uint8_t i = 0; i < 4; i++) {
        lss(&n, (uint8_t)(0x5A + i), 0, 0, 0);
        CHECK(lss_answer(&n, (uint8_t)(0x5A + i)));
        EQ(le32(n.tx[0].data + 1), want[i]);
    }
    lss(&n, 0x11, 0x80, 0, 0); /* 128 is no node-ID */
    CHECK(lss_answer(&n, 0x11) && n.tx[0].data[1] == 1);
    lss(&n, 0x11, 0, 0, 0);
    CHECK(lss_answer(&n, 0x11) && n.tx[0].data[1] == 1);
    lss(&n, 0x13, 0, 0, 0); /* 1 Mbit/s: not supported */
    CHECK(lss_answer(&n, 0x13) && n.tx[0].data[1] == 1);
    lss(&n, 0x13, 1, 3, 0); /* table selector 1: not supported */
    CHECK(lss_answer(&n, 0x13) && n.tx[0].data[1] == 1);
    lss(&n, 0x13, 0, 2, 0); /* 500 kbit/s */
    CHECK(lss_answer(&n, 0x13) && n.tx[0].data[1] == 0);
    lss(&n, 0x11, 42, 0, 0);
    CHECK(lss_answer(&n, 0x11) && n.tx[0].data[1] == 0);
    lss(&n, 0x17, 0, 0, 0);
    CHECK(lss_answer(&n, 0x17) && n.tx[0].data[1] == 0);
    uint8_t bad_dlc[7] = {0x5E};
    rx(&n, 0x7E5, 7, bad_dlc);
    EQ(n.ntx, 0);
    lss(&n, 0x99, 0, 0, 0); /* unknown command specifier: ignored */
    EQ(n.ntx, 0);
    lss(&n, 0x04, 0, 0, 0); /* waiting: the configured node-ID becomes active, boot-up */
    EQ(n.ntx, 1);
    EQ(n.tx[0].id, 0x700 + 42);
    EQ(n.tx[0].dlc, 1);
    EQ(n.tx[0].data[0], 0);
    EQ(n.co.nmt, RD_NMT_PREOP);
    EQ(n.bitrate, 250000); /* the stored bit timing applies from the next boot */
    boot(&n);              /* power cycle: node-ID and bit rate from EEPROM */
    EQ(n.co.node_id, 42);
    EQ(n.bitrate, 500000);
    EQ(n.ntx, 1);
    EQ(n.tx[0].id, 0x700 + 42);
    lss(&n, 0x4C, 0, 0, 0); /* configured now */
    EQ(n.ntx, 0);
}

static void test_activate_bit_timing(void) {
    node n;
    fresh(&n, 1);
    assign(&n, 3);
    lss(&n, 0x04, 1, 0, 0);
    lss(&n, 0x13, 0, 4, 0);
    lss(&n, 0x15, 100, 0, 0); /* switch after 100 ms, silent 100 ms more */
    EQ(n.ntx, 0);
    poll_at(&n, 50000);
    EQ(n.bitrate, 250000);
    poll_at(&n, 100000);
    EQ(n.bitrate, 125000);
    rx8(&n, 0x603, 0x40, 0x00, 0x10, 0, 0); /* silent while switching */
    EQ(n.ntx, 0);
    poll_at(&n, 200000);
    rx8(&n, 0x603, 0x40, 0x00, 0x10, 0, 0);
    EQ(n.ntx, 1);
}

/* ---- fastscan over a bus of several nodes: identical answers merge into one frame ---- */
#define BUS_N 4
static node bus[BUS_N];

static int bus_request(const uint8_t d[8]) {
    int answers = 0;
    for (int i = 0; i < BUS_N; i++) {
        rx(&bus[i], 0x7E5, 8, d);
        if (bus[i].ntx) {
            CHECK(lss_answer(&bus[i], 0x4F));
            answers++;
        }
    }
    return answers;
}

static int fastscan_step(uint32_t id, uint8_t bit, uint8_t sub, uint8_t next) {
    uint8_t d[8] = {
        0x51, (uint8_t)id, (uint8_t)(id >> 8), (uint8_t)(id >> 16), (uint8_t)(id >> 24), bit,
        sub,  next};
    return bus_request(d) > 0;
}

/* The master side of CiA 305 fastscan; 1 and the LSS address if a node was found */
static int fastscan(uint32_t found[4]) {
    if (!fastscan_step(0, 0x80, 0, 0))
        return 0;
    for (uint8_t sub = 0; sub < 4; sub++) {
        uint32_t id = 0;
        for (int bit = 31; bit >= 0; bit--)
            if (!fastscan_step(id, (uint8_t)bit, sub, sub))
                id |= 1u << bit;
        if (!fastscan_step(id, 0, sub, (uint8_t)((sub + 1) & 3)))
            return 0;
        found[sub] = id;
    }
    return 1;
}

static void test_fastscan_bus(void) {
    const uint64_t serials[BUS_N] = {0x5244000000000007ull, 0x5244000000000003ull,
                                     0x52440000F0000000ull, 0x5244000000000004ull};
    for (int i = 0; i < BUS_N; i++)
        fresh(&bus[i], serials[i]);
    int found_mask = 0;
    for (int k = 0; k < BUS_N; k++) {
        uint32_t a[4];
        CHECK(fastscan(a));
        EQ(a[0], RD_CO_VENDOR_ID);
        EQ(a[1], RD_CO_PRODUCT_CODE);
        EQ(a[2], RD_CO_REVISION);
        int which = -1;
        for (int i = 0; i < BUS_N; i++)
            if (bus[i].co.lss.configuring) {
                CHECK(which < 0); /* exactly one node is in configuration state */
                which = i;
            }
        CHECK(which >= 0);
        if (which < 0)
            return;
        EQ(a[3], (uint32_t)serials[which]);
        found_mask |= 1 << which;
        /* the lowest serial is found first */
        for (int i = 0; i < BUS_N; i++)
            if (!(found_mask & (1 << i)))
                CHECK((uint32_t)serials[i] > a[3]);
        assign(&bus[which], (uint8_t)(10 + k));
        for (int i = 0; i < BUS_N; i++)
            if (i != which)
                lss(&bus[i], 0x04, 0, 0, 0);
    }
    EQ(found_mask, (1 << BUS_N) - 1);
    uint32_t a[4];
    CHECK(!fastscan(a)); /* nobody is unconfigured any more */
}

static void test_selective(void) {
    node n;
    fresh(&n, 0x1122334455667788ull);
    assign(&n, 9);
    lss(&n, 0x40, 0, 0, RD_CO_VENDOR_ID);
    lss(&n, 0x41, 0, 0, RD_CO_PRODUCT_CODE);
    lss(&n, 0x42, 0, 0, RD_CO_REVISION);
    lss(&n, 0x43, 0, 0, 0x55667789u); /* another serial */
    EQ(n.ntx, 0);
    lss(&n, 0x43, 0, 0, 0x55667788u); /* out of sequence: no answer */
    EQ(n.ntx, 0);
    lss(&n, 0x40, 0, 0, RD_CO_VENDOR_ID);
    lss(&n, 0x41, 0, 0, RD_CO_PRODUCT_CODE);
    lss(&n, 0x42, 0, 0, RD_CO_REVISION);
    lss(&n, 0x43, 0, 0, 0x55667788u);
    CHECK(lss_answer(&n, 0x44));
    lss(&n, 0x11, 20, 0, 0); /* pending until reset communication */
    CHECK(lss_answer(&n, 0x11));
    EQ(n.co.node_id, 9);
    uint8_t reset_comm[2] = {0x82, 9};
    rx(&n, 0x000, 2, reset_comm);
    EQ(n.co.node_id, 20);
    EQ(n.ntx, 1);
    EQ(n.tx[0].id, 0x700 + 20);
    boot(&n); /* not stored: back to 9 */
    EQ(n.co.node_id, 9);
}

static void test_nmt_heartbeat(void) {
    node n;
    fresh(&n, 2);
    assign(&n, 5);
    poll_at(&n, 0);
    n.ntx = 0;
    poll_at(&n, 999000);
    EQ(n.ntx, 0);
    poll_at(&n, 1000000);
    EQ(n.ntx, 1);
    EQ(n.tx[0].id, 0x705);
    EQ(n.tx[0].data[0], RD_NMT_PREOP);
    uint8_t start_all[2] = {0x01, 0};
    rx(&n, 0x000, 2, start_all);
    EQ(n.co.nmt, RD_NMT_OPERATIONAL);
    n.ntx = 0;
    poll_at(&n, 2000000);
    EQ(n.tx[0].data[0], RD_NMT_OPERATIONAL);
    uint8_t stop_other[2] = {0x02, 6};
    rx(&n, 0x000, 2, stop_other);
    EQ(n.co.nmt, RD_NMT_OPERATIONAL);
    uint8_t stop_long[3] = {0x02, 5, 0}; /* wrong DLC: ignored */
    rx(&n, 0x000, 3, stop_long);
    EQ(n.co.nmt, RD_NMT_OPERATIONAL);
    uint8_t stop[2] = {0x02, 5};
    rx(&n, 0x000, 2, stop);
    EQ(n.co.nmt, RD_NMT_STOPPED);
    rx8(&n, 0x605, 0x40, 0x00, 0x10, 0, 0); /* no SDO while stopped */
    EQ(n.ntx, 0);
    uint8_t preop[2] = {0x80, 5};
    rx(&n, 0x000, 2, preop);
    EQ(n.co.nmt, RD_NMT_PREOP);
    EQ(sdo_write_u(&n, 0x1017, 0, 100, 2), 0);
    EQ(sdo_read_u(&n, 0x1017, 0), 100);
    n.ntx = 0;
    poll_at(&n, 2100000);
    EQ(n.ntx, 1);
    EQ(n.tx[0].id, 0x705);
    uint8_t reset_node[2] = {0x81, 0};
    rx(&n, 0x000, 2, reset_node);
    CHECK(rd_co_poll(&n.co, 2100100) & RD_EV_REBOOT);
    uint8_t reset_comm[2] = {0x82, 5};
    rx(&n, 0x000, 2, reset_comm);
    EQ(n.ntx, 1); /* boot-up */
    EQ(n.tx[0].data[0], 0);
    EQ(n.co.heartbeat_ms, RD_CO_HEARTBEAT_MS); /* back to the default */
}

static void test_sdo_objects_and_aborts(void) {
    node n;
    fresh(&n, 0x5244000012345678ull);
    assign(&n, 7);
    EQ(sdo_read_u(&n, 0x1000, 0), 0);
    EQ(sdo_read_u(&n, 0x1001, 0), 0);
    EQ(sdo_read_u(&n, 0x1014, 0), 0x87);
    EQ(sdo_read_u(&n, 0x1018, 0), 4);
    EQ(sdo_read_u(&n, 0x1018, 1), RD_CO_VENDOR_ID);
    EQ(sdo_read_u(&n, 0x1018, 4), 0x12345678u);
    EQ(sdo_read_u(&n, 0x1200, 1), 0x607);
    EQ(sdo_read_u(&n, 0x1200, 2), 0x587);
    uint8_t b[32], len = 0;
    EQ(sdo_read(&n, 0x1008, 0, b, &len), 0); /* segmented upload */
    EQ(len, strlen(RD_CO_DEVICE_NAME));
    CHECK(memcmp(b, RD_CO_DEVICE_NAME, len) == 0);
    /* registers: the same values as the Modbus tables */
    EQ(sdo_read_u(&n, 0x2000 + RD_HR_BEACON_ID, 0), RD_HR_BEACON_ID_DEFAULT);
    EQ(sdo_read_u(&n, 0x2000 + RD_HR_SYMBOL_PERIOD, 0), RD_HR_SYMBOL_PERIOD_DEFAULT);
    EQ(sdo_read_u(&n, 0x2200 + RD_IR_FW_VERSION, 0), RD_FW_VERSION);
    EQ(sdo_read_u(&n, 0x2200 + RD_IR_SERIAL, 0), 0x5244000012345678ull);
    /* aborts */
    rx8(&n, 0x607, 0x40, 0x00, 0x30, 0, 0);
    EQ(abort_code(&n), RD_SDO_ABORT_NO_OBJECT);
    EQ(n.tx[0].data[1], 0x00);
    EQ(n.tx[0].data[2], 0x30);
    rx8(&n, 0x607, 0x40, 0x18, 0x10, 9, 0);
    EQ(abort_code(&n), RD_SDO_ABORT_NO_SUB);
    rx8(&n, 0x607, 0x40, 0x00, 0x10, 1, 0);
    EQ(abort_code(&n), RD_SDO_ABORT_NO_SUB);
    EQ(sdo_write_u(&n, 0x1000, 0, 1, 4), RD_SDO_ABORT_READ_ONLY);
    EQ(sdo_write_u(&n, 0x2200 + RD_IR_STATUS, 0, 1, 2), RD_SDO_ABORT_READ_ONLY);
    rx8(&n, 0x607, 0x40, (uint8_t)(0x2000 + RD_HR_COMMAND), 0x21, 0, 0);
    EQ(abort_code(&n), RD_SDO_ABORT_WRITE_ONLY);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_BEACON_ID, 0, 5, 2), RD_SDO_ABORT_STATE); /* locked */
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_BEACON_ID, 0, 5, 4), RD_SDO_ABORT_LENGTH);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_BEACON_ID, 0, 5, 1), RD_SDO_ABORT_LENGTH);
    EQ(sdo_write_u(&n, 0x2100, 0, 0x1234, 2), RD_SDO_ABORT_VALUE); /* wrong factory key */
    unlock_factory(&n);
    EQ(sdo_read_u(&n, 0x2100, 0), 1);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_ID_BITS, 0, 17, 2), RD_SDO_ABORT_VALUE);
    EQ(sdo_read_u(&n, 0x2200 + RD_IR_LAST_ERROR, 0), RD_ERR_RANGE);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_COMMAND, 0, 99, 2), RD_SDO_ABORT_VALUE);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_BEACON_ID, 0, 101, 2), 0); /* staged */
    EQ(sdo_read_u(&n, 0x2000 + RD_HR_BEACON_ID, 0), 101);
    EQ(n.live.beacon_id, RD_HR_BEACON_ID_DEFAULT);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_SYMBOL_PERIOD, 0, 0x0000000123456789ull, 6), 0);
    EQ(n.co.regs.staged.symbol_period, 0x0000000123456789ull);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_SYMBOL_PERIOD, 0, RD_HR_SYMBOL_PERIOD_DEFAULT, 6), 0);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_COMMAND, 0, RD_CMD_APPLY, 2), 0);
    CHECK(rd_co_poll(&n.co, 0) & RD_EV_APPLY);
    EQ(n.live.beacon_id, 101);
    /* a config the program check refuses: abort 0x06090030 and EMCY 0x6300 */
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_BEACON_ID, 0, 600, 2), 0);                  /* >= 2^9 */
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_COMMAND, 0, RD_CMD_APPLY, 2), 0xFFFFFFFFu); /* 2 frames */
    EQ(n.ntx, 2);
    EQ(n.tx[0].id, 0x87);
    EQ(n.tx[0].data[0] | (n.tx[0].data[1] << 8), RD_EMCY_DATA_SET);
    EQ(n.tx[0].data[2], 1);
    EQ(n.tx[0].data[3] | (n.tx[0].data[4] << 8), RD_ERR_PROGRAM + RD_PERR_ID);
    EQ(le32(n.tx[1].data + 4), RD_SDO_ABORT_VALUE);
    EQ(sdo_read_u(&n, 0x1001, 0), 1);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_BEACON_ID, 0, 102, 2), 0);
    EQ(sdo_write_u(&n, 0x2000 + RD_HR_COMMAND, 0, RD_CMD_SAVE, 2), 0xFFFFFFFFu); /* EMCY reset */
    EQ(n.ntx, 2);
    EQ(n.tx[0].data[0] | (n.tx[0].data[1] << 8), RD_EMCY_NONE);
    EQ(n.tx[1].id, 0x587);
    EQ(n.tx[1].data[0], 0x60);
    EQ(sdo_read_u(&n, 0x1001, 0), 0);
    /* malformed frames */
    uint8_t short_req[4] = {0x40, 0x00, 0x10, 0};
    rx(&n, 0x607, 4, short_req);
    EQ(n.ntx, 0);
    rd_can_frame remote = {0x607, 8, 1, {0x40, 0x00, 0x10}};
    n.ntx = 0;
    rd_co_rx(&n.co, &remote);
    EQ(n.ntx, 0);
    rx8(&n, 0x607, 0xE0, 0x00, 0x10, 0, 0); /* ccs 7 */
    EQ(abort_code(&n), RD_SDO_ABORT_COMMAND);
    rx8(&n, 0x607, 0xC6, 0x00, 0x10, 0, 8); /* block download */
    EQ(abort_code(&n), RD_SDO_ABORT_COMMAND);
    rx8(&n, 0x607, 0xA4, 0x08, 0x10, 0, 0); /* block upload */
    EQ(abort_code(&n), RD_SDO_ABORT_COMMAND);
    rx8(&n, 0x607, 0x00, 1, 2, 3, 4); /* download segment without a transfer */
    EQ(abort_code(&n), RD_SDO_ABORT_COMMAND);
    rx8(&n, 0x607, 0x60, 0, 0, 0, 0); /* upload segment without a transfer */
    EQ(abort_code(&n), RD_SDO_ABORT_COMMAND);
    /* toggle error in a segmented download and upload */
    rx8(&n, 0x607, 0x21, (uint8_t)(0x2000 + RD_HR_SYMBOL_PERIOD), 0x20, 0, 6);
    EQ(abort_code(&n), 0);
    rx8(&n, 0x607, 0x10 | (1 << 1), 1, 2, 3, 4); /* toggle 1 first */
    EQ(abort_code(&n), RD_SDO_ABORT_TOGGLE);
    rx8(&n, 0x607, 0x40, 0x08, 0x10, 0, 0);
    EQ(n.tx[0].data[0], 0x41);
    rx8(&n, 0x607, 0x70, 0, 0, 0, 0);
    EQ(abort_code(&n), RD_SDO_ABORT_TOGGLE);
    /* segmented download with the wrong announced size, and too many bytes */
    rx8(&n, 0x607, 0x21, (uint8_t)(0x2000 + RD_HR_SYMBOL_PERIOD), 0x20, 0, 8);
    EQ(abort_code(&n), RD_SDO_ABORT_LENGTH);
    rx8(&n, 0x607, 0x20, (uint8_t)(0x2000 + RD_HR_SYMBOL_PERIOD), 0x20, 0, 0); /* no size */
    EQ(abort_code(&n), 0);
    rx8(&n, 0x607, 0x00, 1, 2, 3, 4);
    rx8(&n, 0x607, 0x11, 1, 2, 3, 4); /* 14 bytes for a 6-byte object */
    EQ(abort_code(&n), RD_SDO_ABORT_LENGTH);
    /* client abort ends the transfer silently */
    rx8(&n, 0x607, 0x40, 0x08, 0x10, 0, 0);
    rx8(&n, 0x607, 0x80, 0x08, 0x10, 0, 0);
    EQ(n.ntx, 0);
    rx8(&n, 0x607, 0x60, 0, 0, 0, 0);
    EQ(abort_code(&n), RD_SDO_ABORT_COMMAND);
    /* timeout */
    EQ(sdo_write_u(&n, 0x1017, 0, 0, 2), 0); /* no heartbeat in between */
    poll_at(&n, 5000000);
    rx8(&n, 0x607, 0x40, 0x08, 0x10, 0, 0);
    n.ntx = 0;
    poll_at(&n, 5000000 + RD_CO_SDO_TIMEOUT_MS * 1000u - 1);
    EQ(n.ntx, 0);
    poll_at(&n, 5000000 + RD_CO_SDO_TIMEOUT_MS * 1000u);
    EQ(abort_code(&n), RD_SDO_ABORT_TIMEOUT);
    EQ(n.tx[0].data[1] | (n.tx[0].data[2] << 8), 0x1008);
}

/* tag = SipHash-2-4(key, op || serial || nonce || args), as credentials.h */
static void tag_of(const uint8_t *key, uint8_t op, const uint8_t *serial, const uint8_t *nonce,
                   const uint8_t *args, uint8_t n, uint8_t *tag) {
    rd_sip s;
    rd_sip_init(&s, key);
    rd_sip_byte(&s, op);
    rd_sip_bytes(&s, serial, 8);
    rd_sip_bytes(&s, nonce, 8);
    rd_sip_bytes(&s, args, n);
    uint64_t m = rd_sip_final(&s);
    for (int k = 0; k < 8; k++)
        tag[k] = (uint8_t)(m >> (8 * k));
}

static uint32_t unlock_with(node *n, const uint8_t *key, int corrupt) {
    uint8_t nonce[8], len = 0, tag[8];
    EQ(sdo_read(n, 0x2300, 0, nonce, &len), 0);
    EQ(len, 8);
    tag_of(key, RD_SOP_UNLOCK, n->co.regs.cred.serial, nonce, 0, 0, tag);
    tag[0] ^= (uint8_t)corrupt;
    return sdo_write(n, 0x2301, 0, tag, 8);
}

static void test_credentials(void) {
    node n;
    fresh(&n, 0x5244000000000042ull);
    assign(&n, 11);
    uint8_t factory[16], key[16];
    rd_cred_factory_key(n.co.regs.cred.serial, factory);
    for (int i = 0; i < 16; i++)
        key[i] = (uint8_t)(0xA0 + i);
    EQ(unlock_with(&n, factory, 1), RD_SDO_ABORT_VALUE);
    EQ(sdo_read_u(&n, 0x2200 + RD_IR_LAST_ERROR, 0), RD_ERR_BAD_KEY);
    EQ(unlock_with(&n, factory, 0), 0);
    EQ(n.co.regs.unlocked, 1);
    rx8(&n, 0x60B, 0x40, 0x01, 0x23, 0, 0); /* unlock response is write-only */
    EQ(abort_code(&n), RD_SDO_ABORT_WRITE_ONLY);
    /* set key: key ^ key stream || tag under the current (factory) key */
    uint8_t nonce[8], len = 0, arg[24];
    EQ(sdo_read(&n, 0x2300, 0, nonce, &len), 0);
    for (uint8_t blk = 0; blk < 2; blk++) {
        uint8_t ks[8];
        tag_of(factory, 'K', n.co.regs.cred.serial, nonce, &blk, 1, ks);
        for (int k = 0; k < 8; k++)
            arg[8 * blk + k] = (uint8_t)(key[8 * blk + k] ^ ks[k]);
    }
    tag_of(factory, RD_SOP_SET_KEY, n.co.regs.cred.serial, nonce, arg, 16, arg + 16);
    EQ(sdo_write(&n, 0x2302, 0, arg, 23), RD_SDO_ABORT_LENGTH);
    EQ(sdo_write(&n, 0x2302, 0, arg, 24), 0);
    EQ(n.co.store.key.set, 1);
    EQ(sdo_write_u(&n, 0x2100, 0, RD_UNLOCK_KEY, 2), RD_SDO_ABORT_VALUE); /* factory key gone */
    /* a stored node-ID of a beacon with a key moves for good only inside a session */
    lss(&n, 0x04, 1, 0, 0);
    lss(&n, 0x11, 12, 0, 0);
    lss(&n, 0x17, 0, 0, 0);
    CHECK(lss_answer(&n, 0x17) && n.tx[0].data[1] == 0xFF && n.tx[0].data[2] == 1);
    lss(&n, 0x04, 0, 0, 0);
    EQ(unlock_with(&n, key, 0), 0);
    lss(&n, 0x04, 1, 0, 0);
    lss(&n, 0x17, 0, 0, 0);
    CHECK(lss_answer(&n, 0x17) && n.tx[0].data[1] == 0);
    lss(&n, 0x04, 0, 0, 0);
    boot(&n);
    EQ(n.co.node_id, 12);
    /* wrong answers lock out: from the 4th on the node refuses for a while */
    for (int i = 0; i < 3; i++)
        EQ(unlock_with(&n, key, 1), RD_SDO_ABORT_VALUE);
    EQ(unlock_with(&n, key, 0), RD_SDO_ABORT_STATE);
    EQ(sdo_read_u(&n, 0x2200 + RD_IR_LAST_ERROR, 0), RD_ERR_LOCKED_OUT);
}

/* The application on the CAN variant: a stored config that cannot be transmitted is an EMCY
 * right after the boot-up message. */
static void test_app_boot_emcy(void) {
    static node n;
    static rd_app app;
    fresh(&n, 3);
    assign(&n, 4);
    rd_config bad;
    rd_config_defaults(&bad);
    bad.beacon_id = 600; /* >= 2^id_bits */
    rd_store st;
    rd_config tmp;
    rd_store_load(&st, &n.port, &tmp);
    EQ(rd_store_save(&st, &bad), 0);
    n.ntx = 0;
    rd_app_init(&app, &n.port);
    EQ(n.ntx, 2);
    EQ(n.tx[0].id, 0x704);
    EQ(n.tx[1].id, 0x84);
    EQ(n.tx[1].data[0] | (n.tx[1].data[1] << 8), RD_EMCY_DATA_SET);
    EQ(n.tx[1].data[3] | (n.tx[1].data[4] << 8), RD_ERR_PROGRAM + RD_PERR_ID);
}

int main(void) {
    test_unconfigured_boot_and_lss();
    test_activate_bit_timing();
    test_fastscan_bus();
    test_selective();
    test_nmt_heartbeat();
    test_sdo_objects_and_aborts();
    test_credentials();
    test_app_boot_emcy();
    if (failures) {
        fprintf(stderr, "canopen_test: %d check(s) failed\n", failures);
        return 1;
    }
    printf("canopen_test: ok\n");
    return 0;
}
