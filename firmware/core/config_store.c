/* config_store.c - A/B config copies in EEPROM, see config_store.h and SPEC.md §8.6. */
#include "config_store.h"

#include "crc16.h"

/* Byte k (0 .. RD_STORE_COPY_SIZE-1) of the image of a copy holding cfg with sequence seq. The CRC
 * bytes are passed in because they depend on all the others. */
static uint8_t image_byte(const rd_config *cfg, uint16_t seq, uint16_t crc, uint16_t k) {
    if (k == 0)
        return RD_STORE_COMMIT;
    if (k == 1)
        return RD_CONFIG_LAYOUT_VERSION;
    if (k == 2)
        return (uint8_t)(seq >> 8);
    if (k == 3)
        return (uint8_t)seq;
    if (k == 4)
        return RD_STORE_PAYLOAD;
    if (k < 5u + RD_STORE_PAYLOAD) {
        uint16_t w = rd_config_word(cfg, (uint16_t)((k - 5u) / 2u));
        return (uint8_t)(((k - 5u) & 1u) ? w : (w >> 8));
    }
    return (uint8_t)(k == 5u + RD_STORE_PAYLOAD ? crc : (crc >> 8)); /* CRC low byte first */
}

uint8_t rd_store_read_copy(const rd_port *port, uint16_t base, rd_config *out, uint16_t *seq) {
    if (port->eeprom_size < RD_STORE_EEPROM_MIN)
        return 0;
    uint8_t hdr[5];
    uint16_t crc = RD_CRC16_INIT;
    for (uint8_t k = 0; k < 5; k++) {
        hdr[k] = port->eeprom_read(port->ctx, (uint16_t)(base + k));
        crc = rd_crc16_update(crc, hdr[k]);
    }
    if (hdr[0] != RD_STORE_COMMIT || hdr[1] != RD_CONFIG_LAYOUT_VERSION ||
        hdr[4] != RD_STORE_PAYLOAD)
        return 0;
    rd_config_defaults(out); /* every field is then overwritten from the payload */
    for (uint16_t i = 0; i < RD_CONFIG_WORDS; i++) {
        uint8_t hi = port->eeprom_read(port->ctx, (uint16_t)(base + 5u + 2u * i));
        uint8_t lo = port->eeprom_read(port->ctx, (uint16_t)(base + 6u + 2u * i));
        crc = rd_crc16_update(rd_crc16_update(crc, hi), lo);
        rd_config_set_word(out, i, (uint16_t)(((uint16_t)hi << 8) | lo));
    }
    uint8_t c0 = port->eeprom_read(port->ctx, (uint16_t)(base + 5u + RD_STORE_PAYLOAD));
    uint8_t c1 = port->eeprom_read(port->ctx, (uint16_t)(base + 6u + RD_STORE_PAYLOAD));
    if (crc != (uint16_t)(((uint16_t)c1 << 8) | c0) || !rd_config_fields_ok(out))
        return 0;
    *seq = (uint16_t)(((uint16_t)hdr[2] << 8) | hdr[3]);
    return 1;
}

uint8_t rd_store_load(rd_store *s, const rd_port *port, rd_config *out) {
    rd_config b; /* one config on the stack: A is read straight into *out */
    uint16_t sa = 0, sb = 0;
    uint8_t va = rd_store_read_copy(port, RD_STORE_COPY_A, out, &sa);
    uint8_t vb = rd_store_read_copy(port, RD_STORE_COPY_B, &b, &sb);
    s->port = port;
    /* serial-number arithmetic: B is newer than A when (int16)(sb - sa) > 0 */
    if (vb && (!va || (uint16_t)(sb - sa) - 1u < 0x7FFFu)) {
        *out = b;
        s->seq = sb;
        s->slot = RD_STORE_SLOT_B;
    } else if (va) {
        s->seq = sa;
        s->slot = RD_STORE_SLOT_A;
    } else {
        rd_config_defaults(out);
        s->seq = 0;
        s->slot = RD_STORE_NONE;
    }
    return s->slot;
}

static void write_if_different(const rd_port *port, uint16_t addr, uint8_t v) {
    if (port->eeprom_read(port->ctx, addr) != v)
        port->eeprom_write(port->ctx, addr, v);
}

uint8_t rd_store_save(rd_store *s, const rd_config *cfg) {
    const rd_port *port = s->port;
    if (port->eeprom_size < RD_STORE_EEPROM_MIN)
        return 1;
    uint16_t base = s->slot == RD_STORE_SLOT_A ? RD_STORE_COPY_B : RD_STORE_COPY_A;
    uint16_t seq = (uint16_t)(s->seq + 1u);
    uint16_t crc = RD_CRC16_INIT;
    for (uint16_t k = 0; k < 5u + RD_STORE_PAYLOAD; k++)
        crc = rd_crc16_update(crc, image_byte(cfg, seq, 0, k));
    /* (1) invalidate, (2) everything but the commit byte, (3) commit */
    write_if_different(port, base, 0x00);
    for (uint16_t k = 1; k < RD_STORE_COPY_SIZE; k++)
        write_if_different(port, (uint16_t)(base + k), image_byte(cfg, seq, crc, k));
    write_if_different(port, base, RD_STORE_COMMIT);
    /* read back */
    rd_config back;
    uint16_t bseq;
    if (!rd_store_read_copy(port, base, &back, &bseq) || bseq != seq)
        return 1;
    for (uint16_t i = 0; i < RD_CONFIG_WORDS; i++)
        if (rd_config_word(&back, i) != rd_config_word(cfg, i))
            return 1;
    s->seq = seq;
    s->slot = base == RD_STORE_COPY_A ? RD_STORE_SLOT_A : RD_STORE_SLOT_B;
    return 0;
}
