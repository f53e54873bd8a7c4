/* fuzz_canopen_frame.c - libFuzzer target: arbitrary CAN frames and timing into the CANopen node
 * of the CAN variant (rd_co: NMT, SDO, LSS, object values, registers, config store). Input:
 *   byte 0: node-ID to configure first (0: stay unconfigured), byte 1: bit0 start unlocked
 *   then records [selector][dlc|rtr<<7][8 data bytes][poll delay, 10 ms units]: selector picks
 *   the COB-ID (NMT, SDO request of this node or another, LSS, any).
 * Checked for every frame sent: an 11-bit identifier, at most 8 bytes, a COB-ID of this node
 * (boot-up/heartbeat, EMCY, SDO answer) or the LSS answer; an SDO answer is always 8 bytes. */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "canopen.h"

typedef struct bench {
    rd_port port;
    rd_co co;
    rd_config live;
    uint8_t eeprom[1024];
} bench;

static uint8_t ee_read(void *ctx, uint16_t a) {
    return ((bench *)ctx)->eeprom[a];
}
static void ee_write(void *ctx, uint16_t a, uint8_t v) {
    ((bench *)ctx)->eeprom[a] = v;
}
static void can_send(void *ctx, const rd_can_frame *f) {
    const bench *b = (const bench *)ctx;
    uint8_t node = b->co.node_id;
    if (f->id > 0x7FF || f->dlc > 8)
        abort();
    if (f->id == RD_CO_COB_LSS_TX)
        return;
    if (node == RD_CO_NODE_UNSET)
        abort(); /* without a node-ID only LSS answers */
    if (f->id == (uint16_t)(RD_CO_COB_SDO_TX + node)) {
        if (f->dlc != 8)
            abort();
        return;
    }
    if (f->id != (uint16_t)(RD_CO_COB_HEARTBEAT + node) &&
        f->id != (uint16_t)(RD_CO_COB_EMCY + node))
        abort();
}
static void can_config(void *ctx, uint32_t bitrate) {
    (void)ctx;
    if (bitrate != 125000UL && bitrate != 250000UL && bitrate != 500000UL)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 2)
        return 0;
    static bench b;
    memset(&b, 0, sizeof b);
    memset(b.eeprom, 0xFF, sizeof b.eeprom);
    b.port.ctx = &b;
    b.port.eeprom_size = sizeof b.eeprom;
    b.port.eeprom_read = ee_read;
    b.port.eeprom_write = ee_write;
    b.port.can_send = can_send;
    b.port.can_config = can_config;
    if (data[0] >= 1 && data[0] <= 127) { /* a stored node-ID, as LSS store leaves it */
        rd_nv n;
        rd_nv_load(&n, &b.port, RD_CO_NV_SETTINGS);
        rd_nv_store(&n, &b.port, 0x52000300UL | data[0]);
    }
    rd_co_init(&b.co, &b.port, &b.live);
    if (data[1] & 1u) {
        b.co.regs.unlocked = 1;
        b.co.regs.unlock_until_s = 1000;
    }
    uint32_t now = 0;
    rd_co_poll(&b.co, now);
    static const uint16_t cobs[] = {0x000, 0x600, 0x7E5, 0x601, 0x67F, 0x080, 0x700};
    for (size_t i = 2; i + 11 <= size; i += 11) {
        rd_can_frame f;
        uint8_t sel = data[i];
        f.id = sel < 0xF0u ? cobs[sel % 7u] : (uint16_t)(((sel & 7u) << 8) | data[i + 2]);
        if (f.id == 0x600)
            f.id = (uint16_t)(0x600 + b.co.node_id);
        f.dlc = (uint8_t)(data[i + 1] & 0x0Fu);
        if (f.dlc > 8)
            f.dlc = 8;
        f.rtr = (uint8_t)(data[i + 1] >> 7);
        memcpy(f.data, data + i + 2, 8);
        rd_co_rx(&b.co, &f);
        now += (uint32_t)data[i + 10] * 10000u;
        rd_co_poll(&b.co, now);
        if (b.co.sdo.len > sizeof b.co.sdo.buf || b.co.sdo.pos > b.co.sdo.len)
            abort();
    }
    return 0;
}
