/* encoder.h - one packet of symbols for a beacon configuration (SPEC §3).
 *
 * The encoder turns (coding, ID, bits, header) into the packet's symbol string, exactly the string
 * `ringdot protocol encode` prints and protocol/vectors/ hold:
 *   rupsook  H/L      long header LHHHL or short HHHL, Manchester 0 -> LH, 1 -> HL (eq. 5.1, 5.2)
 *   tupsook  X/Y      header YXXXY, Manchester 1 -> XY, 0 -> YX (dissertation §4.1)
 *   upsook   F/M/S    F (HF header), M (SFD), then 1 -> M, 0 -> S (dissertation §3)
 *   ufsook   F/M/S    F (HF header), M (SFD), then 1 -> M, 0 -> S (dissertation §2)
 *   lookup   1/0      header 1110, then the B ID bits (Lookup paper §III-B)
 *   spb      HL       SPB measurement pattern, no header (eq. 5.24)
 *   steady   H        constant logical 1
 *   off      O        both LEDs dark
 * Bits are sent most significant first. The functions here check only what the symbol string
 * depends on; timing is checked by rd_program_check() (program.h).
 */
#ifndef RD_ENCODER_H
#define RD_ENCODER_H

#include <stdint.h>

#include "registers.h"

/* Longest packet: RUPSOOK or TUPSOOK with 16 bits = 5 + 32 symbols. */
#define RD_MAX_SYMBOLS 37

/* Error codes of rd_program_check (0 = valid) are RD_PERR_* in gen/registers.h, generated from
 * protocol/registers.yaml (enum program_error) so that host tools name the same reasons. */

/* Number of symbols of one packet for `cfg`, or the negative RD_PERR_* code when the coding, bits,
 * ID or header are not valid. */
int rd_encode_length(const rd_config *cfg);

/* Writes the packet's symbols into `out` followed by a NUL (needs RD_MAX_SYMBOLS + 1 bytes).
 * Returns the number of symbols, or the negative RD_PERR_* code (then out holds ""). */
int rd_encode(const rd_config *cfg, char *out);

/* Name of a coding ("rupsook", ...), header ("long"/"short"), led_keys ("both", "ring",
 * "ring_dot"); "?" for unknown values. */
const char *rd_coding_name(uint8_t coding);
const char *rd_header_name(uint8_t header);
const char *rd_keys_name(uint8_t keys);

#endif
