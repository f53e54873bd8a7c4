/* config_store.c - A/B config copies in EEPROM, see config_store.h and SPEC.md §8.6. */
#include "config_store.h"

#include "crc16.h"

/* Byte k (0 .. RD_STORE_COPY_SIZE-1) of the image of a copy holding cfg and key with sequence seq.
 * The CRC bytes are passed in because they depend on all the others. */
static uint8_t image_byte(const rd_config *cfg, const rd_store_key *key, uint16_t seq, uint16_t crc,
                          uint16_t k) {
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
    if (k < 5u + RD_STORE_PAYLOAD_V1) {
        uint16_t w = rd_config_word(cfg, (uint16_t)((k - 5u) / 2u));
        return (uint8_t)(((k - 5u) & 1u) ? w : (w >> 8));
    }
    if (k == 5u + RD_STORE_PAYLOAD_V1)
        return key->set;
    if (k < 5u + RD_STORE_PAYLOAD)
        return key->key[k - 6u - RD_STORE_PAYLOAD_V1];
    return (uint8_t)(k == 5u + RD_STORE_PAYLOAD ? crc : (crc >> 8)); /* CRC low byte first */
}

uint8_t rd_store_read_copy(const rd_port *port, uint16_t base, rd_config *out, uint16_t *seq,
                           rd_store_key *key) {
    if (port->eeprom_size < RD_STORE_EEPROM_MIN)
        return 0;
    uint8_t hdr[5];
    uint16_t crc = RD_CRC16_INIT;
    for (uint8_t k = 0; k < 5; k++) {
        hdr[k] = port->eeprom_read(port->ctx, (uint16_t)(base + k));
        crc = rd_crc16_update(crc, hdr[k]);
    }
    uint8_t payload = hdr[4];
    if (hdr[0] != RD_STORE_COMMIT || hdr[1] != RD_CONFIG_LAYOUT_VERSION ||
        (payload != RD_STORE_PAYLOAD && payload != RD_STORE_PAYLOAD_V1))
        return 0;
    rd_config_defaults(out); /* every field is then overwritten from the payload */
    for (uint16_t i = 0; i < RD_CONFIG_WORDS; i++) {
        uint8_t hi = port->eeprom_read(port->ctx, (uint16_t)(base + 5u + 2u * i));
        uint8_t lo = port->eeprom_read(port->ctx, (uint16_t)(base + 6u + 2u * i));
        crc = rd_crc16_update(rd_crc16_update(crc, hi), lo);
        rd_config_set_word(out, i, (uint16_t)(((uint16_t)hi << 8) | lo));
    }
    uint8_t key_set = 0;
    for (uint16_t k = RD_STORE_PAYLOAD_V1; k < payload; k++) {
        uint8_t b = port->eeprom_read(port->ctx, (uint16_t)(base + 5u + k));
        crc = rd_crc16_update(crc, b);
        if (k == RD_STORE_PAYLOAD_V1)
            key_set = b;
        else if (key)
            key->key[k - 1u - RD_STORE_PAYLOAD_V1] = b;
    }
    if (key)
        key->set = key_set;
    uint8_t c0 = port->eeprom_read(port->ctx, (uint16_t)(base + 5u + payload));
    uint8_t c1 = port->eeprom_read(port->ctx, (uint16_t)(base + 6u + payload));
    if (crc != (uint16_t)(((uint16_t)c1 << 8) | c0) || !rd_config_fields_ok(out) || key_set > 1u)
        return 0;
    *seq = (uint16_t)(((uint16_t)hdr[2] << 8) | hdr[3]);
    return 1;
}

uint8_t rd_store_load(rd_store *s, const rd_port *port, rd_config *out) {
    rd_config b; /* one config on the stack: A is read straight into *out */
    rd_store_key kb;
    uint16_t sa = 0, sb = 0;
    uint8_t va = rd_store_read_copy(port, RD_STORE_COPY_A, out, &sa, &s->key);
    uint8_t vb = rd_store_read_copy(port, RD_STORE_COPY_B, &b, &sb, &kb);
    s->port = port;
    s->wrote = 0;
    /* serial-number arithmetic: B is newer than A when (int16)(sb - sa) > 0 */
    if (vb && (!va || (uint16_t)(sb - sa) - 1u < 0x7FFFu)) {
        *out = b;
        s->key = kb;
        s->seq = sb;
        s->slot = RD_STORE_SLOT_B;
    } else if (va) {
        s->seq = sa;
        s->slot = RD_STORE_SLOT_A;
    } else {
        rd_config_defaults(out);
        s->key.set = 0;
        s->seq = 0;
        s->slot = RD_STORE_NONE;
    }
    if (!s->key.set)
        for (uint8_t i = 0; i < RD_STORE_KEY_BYTES; i++)
            s->key.key[i] = 0;
    return s->slot;
}

void rd_store_read_newest(const rd_store *s, rd_config *out) {
    uint16_t seq;
    uint16_t base = s->slot == RD_STORE_SLOT_A ? RD_STORE_COPY_A : RD_STORE_COPY_B;
    if (s->slot == RD_STORE_NONE || !rd_store_read_copy(s->port, base, out, &seq, 0))
        rd_config_defaults(out);
}

/* CRC of the image of cfg + key with sequence seq (all bytes before the CRC) */
static uint16_t image_crc(const rd_config *cfg, const rd_store_key *key, uint16_t seq) {
    uint16_t crc = RD_CRC16_INIT;
    for (uint16_t k = 0; k < 5u + RD_STORE_PAYLOAD; k++)
        crc = rd_crc16_update(crc, image_byte(cfg, key, seq, 0, k));
    return crc;
}

/* 1 if copy `base` is byte for byte the image of cfg + key with sequence seq. Compared in place:
 * no config copy on the stack (the save runs deep inside the Modbus handler). */
static uint8_t copy_holds(const rd_port *port, uint16_t base, const rd_config *cfg,
                          const rd_store_key *key, uint16_t seq) {
    uint16_t crc = image_crc(cfg, key, seq);
    for (uint16_t k = 0; k < RD_STORE_COPY_SIZE; k++)
        if (port->eeprom_read(port->ctx, (uint16_t)(base + k)) != image_byte(cfg, key, seq, crc, k))
            return 0;
    return 1;
}

uint8_t rd_store_is_newest(const rd_store *s, const rd_config *cfg) {
    if (s->slot == RD_STORE_NONE || s->port->eeprom_size < RD_STORE_EEPROM_MIN)
        return 0;
    uint16_t newest = s->slot == RD_STORE_SLOT_A ? RD_STORE_COPY_A : RD_STORE_COPY_B;
    return copy_holds(s->port, newest, cfg, &s->key, s->seq);
}

static void write_if_different(rd_store *s, uint16_t addr, uint8_t v) {
    if (s->port->eeprom_read(s->port->ctx, addr) != v) {
        s->port->eeprom_write(s->port->ctx, addr, v);
        s->wrote = 1;
    }
}

uint8_t rd_store_save_key(rd_store *s, const rd_config *cfg, const rd_store_key *key) {
    const rd_port *port = s->port;
    s->wrote = 0;
    if (port->eeprom_size < RD_STORE_EEPROM_MIN)
        return 1;
    uint16_t newest = s->slot == RD_STORE_SLOT_A ? RD_STORE_COPY_A : RD_STORE_COPY_B;
    if (s->slot != RD_STORE_NONE && copy_holds(port, newest, cfg, key, s->seq))
        return 0; /* already stored: no EEPROM wear */
    uint16_t base = s->slot == RD_STORE_SLOT_A ? RD_STORE_COPY_B : RD_STORE_COPY_A;
    uint16_t seq = (uint16_t)(s->seq + 1u);
    uint16_t crc = image_crc(cfg, key, seq);
    /* (1) invalidate, (2) everything but the commit byte, (3) commit */
    write_if_different(s, base, 0x00);
    for (uint16_t k = 1; k < RD_STORE_COPY_SIZE; k++)
        write_if_different(s, (uint16_t)(base + k), image_byte(cfg, key, seq, crc, k));
    write_if_different(s, base, RD_STORE_COMMIT);
    if (!copy_holds(port, base, cfg, key, seq))
        return 1;
    s->seq = seq;
    s->slot = base == RD_STORE_COPY_A ? RD_STORE_SLOT_A : RD_STORE_SLOT_B;
    s->key = *key;
    return 0;
}

uint8_t rd_store_save(rd_store *s, const rd_config *cfg) {
    return rd_store_save_key(s, cfg, &s->key);
}
