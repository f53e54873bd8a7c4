/* serial_ops.h - FC 65 (user-defined): operations addressed by serial number, so that beacons
 * which share one Modbus address can still be told apart, unlocked and re-addressed (SPEC.md
 * §8.7). Only a beacon whose serial matches answers; the others stay silent.
 *
 *   sub 1 SCAN         [bits, serial 8]            -> [serial 8, nonce 8, flags]   no key
 *   sub 2 UNLOCK       [serial 8, tag 8]           -> [serial 8]                  starts a session
 *   sub 3 SET_ADDRESS  [serial 8, address, tag 8]  -> [serial 8, address]         saved, at once
 *   sub 4 SET_KEY      [serial 8, key^ks 16, tag 8] -> [serial 8]                  saved
 *
 * SCAN matches the first `bits` (0..64) bits of the serial, most significant first: a host finds
 * every serial behind one address by splitting the prefix where answers collide (like CANopen LSS
 * fastscan). flags: bit0 a beacon key is set, bit1 locked out. tag = SipHash-2-4 under the beacon
 * key of sub || serial || nonce || arguments (credentials.h); ks = the key stream of that nonce.
 * Exceptions: 01 unknown sub, 03 value or tag, 04 EEPROM, 06 locked out or rate-limited. A frame
 * of the wrong length for its sub-function gets no answer (it may be another beacon's answer).
 */
#ifndef RD_SERIAL_OPS_H
#define RD_SERIAL_OPS_H

#include <stdint.h>

enum { RD_SOP_SCAN = 1, RD_SOP_UNLOCK = 2, RD_SOP_SET_ADDRESS = 3, RD_SOP_SET_KEY = 4 };

/* rd_mb_handler.user (ctx = rd_regs *) */
uint16_t rd_serial_ops(void *ctx, uint8_t *pdu, uint16_t dlen);

#endif
