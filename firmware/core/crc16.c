/* crc16.c - CRC-16/MODBUS, see crc16.h. */
#include "crc16.h"

uint16_t rd_crc16_update(uint16_t crc, uint8_t byte) {
    crc ^= byte;
    for (uint8_t i = 0; i < 8; i++) {
        if (crc & 1u)
            crc = (uint16_t)((crc >> 1) ^ 0xA001u);
        else
            crc = (uint16_t)(crc >> 1);
    }
    return crc;
}

uint16_t rd_crc16(const uint8_t *data, uint16_t n) {
    uint16_t crc = RD_CRC16_INIT;
    for (uint16_t i = 0; i < n; i++)
        crc = rd_crc16_update(crc, data[i]);
    return crc;
}
