/* nv_counter.c - power-cut-safe 32-bit EEPROM value, see nv_counter.h. */
#include "nv_counter.h"

#include "crc16.h"

static uint8_t read_copy(const rd_port *port, uint16_t base, uint16_t *seq, uint32_t *value) {
    uint8_t b[RD_NV_COPY_SIZE];
    if ((uint32_t)base + RD_NV_COPY_SIZE > port->eeprom_size)
        return 0;
    for (uint8_t k = 0; k < RD_NV_COPY_SIZE; k++)
        b[k] = port->eeprom_read(port->ctx, (uint16_t)(base + k));
    if (rd_crc16(b, 6) != (uint16_t)(b[6] | ((uint16_t)b[7] << 8)))
        return 0;
    *seq = (uint16_t)(((uint16_t)b[0] << 8) | b[1]);
    *value = ((uint32_t)b[2] << 24) | ((uint32_t)b[3] << 16) | ((uint32_t)b[4] << 8) | b[5];
    return 1;
}

void rd_nv_load(rd_nv *n, const rd_port *port, uint16_t base) {
    uint16_t s0 = 0, s1 = 0;
    uint32_t v0 = 0, v1 = 0;
    uint8_t ok0 = read_copy(port, base, &s0, &v0);
    uint8_t ok1 = read_copy(port, (uint16_t)(base + RD_NV_COPY_SIZE), &s1, &v1);
    n->base = base;
    /* serial-number arithmetic as in the config store */
    if (ok1 && (!ok0 || (uint16_t)(s1 - s0) - 1u < 0x7FFFu)) {
        n->newest = 1, n->seq = s1, n->value = v1;
    } else if (ok0) {
        n->newest = 0, n->seq = s0, n->value = v0;
    } else {
        n->newest = 2, n->seq = 0, n->value = 0;
    }
}

void rd_nv_store(rd_nv *n, const rd_port *port, uint32_t value) {
    if (n->value == value)
        return; /* also 0 while no copy is valid: that is what a load reads */
    uint8_t to = n->newest == 0 ? 1u : 0u;
    uint16_t base = (uint16_t)(n->base + to * RD_NV_COPY_SIZE);
    if ((uint32_t)base + RD_NV_COPY_SIZE > port->eeprom_size)
        return;
    uint16_t seq = (uint16_t)(n->seq + 1u);
    uint8_t b[RD_NV_COPY_SIZE] = {(uint8_t)(seq >> 8),    (uint8_t)seq,
                                  (uint8_t)(value >> 24), (uint8_t)(value >> 16),
                                  (uint8_t)(value >> 8),  (uint8_t)value};
    uint16_t crc = rd_crc16(b, 6);
    b[6] = (uint8_t)crc;
    b[7] = (uint8_t)(crc >> 8);
    for (uint8_t k = 0; k < RD_NV_COPY_SIZE; k++)
        if (port->eeprom_read(port->ctx, (uint16_t)(base + k)) != b[k])
            port->eeprom_write(port->ctx, (uint16_t)(base + k), b[k]);
    n->newest = to;
    n->seq = seq;
    n->value = value;
}
