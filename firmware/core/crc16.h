/* crc16.h - CRC-16/MODBUS: reflected polynomial 0xA001 (0x8005), initial value 0xFFFF, no final
 * XOR.
 *
 * The check value of the ASCII string "123456789" is 0x4B37. On the wire the CRC is sent low byte
 * first; running the CRC over a whole frame including its CRC bytes therefore gives 0.
 */
#ifndef RD_CRC16_H
#define RD_CRC16_H

#include <stdint.h>

#define RD_CRC16_INIT 0xFFFFu

/* CRC after one more byte. Bitwise (no table): 8 shift/xor steps, no RAM or flash table. */
uint16_t rd_crc16_update(uint16_t crc, uint8_t byte);

/* CRC of n bytes starting from RD_CRC16_INIT. */
uint16_t rd_crc16(const uint8_t *data, uint16_t n);

#endif
