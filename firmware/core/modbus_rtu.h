/* modbus_rtu.h - allocation-free Modbus RTU server: frame assembler and request handler.
 *
 * The assembler collects bytes with their arrival times (end of the stop bit, wrapping µs). One
 * rule ends a frame: a silence of at least t3.5 between the end of its last byte and the start of
 * the next one (SPEC.md §8.1). A byte's start is one character time before its arrival, so the
 * idle check may only decide once t3.5 + one character have passed since the last arrival: before
 * that a byte may be on the wire. A silence longer than t1.5 inside a frame marks it bad
 * (discarded at its end). t1.5/t3.5 are 1.5/3.5 character times (11 bits each) up to 19200 Bd and
 * fixed at 750 µs / 1750 µs above (Modbus over Serial Line V1.02, §2.5.1.1).
 *
 * The handler checks address and CRC, keeps the serial-line diagnostics counters and serves FC 03,
 * 04, 06, 16, 08, 17, 43/14 and the user-defined FC 65 (rd_mb_handler.user); register access goes
 * through rd_mb_handler (regs.c). Broadcasts are counted and otherwise ignored: nothing on this
 * beacon is both harmless and useful for every beacon at once (SPEC.md §8.7). The response is built
 * in place in buf[] (one 256-byte buffer for request and response). See SPEC.md §8.
 *
 * Use from one context (the main loop): for every byte call rd_mb_ended_by() and, if it says so,
 * rd_mb_end() and send its response before rd_mb_rx(); call rd_mb_ended()/rd_mb_end() when idle.
 */
#ifndef RD_MODBUS_RTU_H
#define RD_MODBUS_RTU_H

#include <stdint.h>

#define RD_MB_MAX_ADU 256u     /* longest RTU frame: address + 253-byte PDU + CRC */
#define RD_MB_MAX_READ 125u    /* FC 03/04 quantity limit */
#define RD_MB_MAX_WRITE 123u   /* FC 16 quantity limit */
#define RD_MB_SERVER_ID 0x52u  /* FC 17 server ID byte ('R') */
#define RD_MB_FC_RINGDOT 0x41u /* FC 65, user-defined: operations addressed by serial number */

/* Modbus exception codes */
enum {
    RD_MB_EX_ILLEGAL_FUNCTION = 1,
    RD_MB_EX_ILLEGAL_ADDRESS = 2,
    RD_MB_EX_ILLEGAL_VALUE = 3,
    RD_MB_EX_DEVICE_FAILURE = 4,
    RD_MB_EX_DEVICE_BUSY = 6
};
/* rd_mb_handler.user result: exception `code` (else the response PDU length, 0: no response) */
#define RD_MB_USER_EXCEPTION(code) ((uint16_t)(0x8000u | (code)))

enum { RD_MB_HOLDING = 0, RD_MB_INPUT = 1 };

/* Serial-line diagnostics counters (FC 08 sub-functions 0x0B..0x12, in that order) and gap
 * discards. */
typedef struct rd_mb_counters {
    uint16_t bus_message;        /* good CRC, any address */
    uint16_t bus_comm_error;     /* bad CRC or shorter than 4 bytes */
    uint16_t bus_exception;      /* exception responses sent */
    uint16_t server_message;     /* addressed to us or broadcast */
    uint16_t server_no_response; /* addressed to us, not answered (broadcast, listen-only) */
    uint16_t server_nak;         /* always 0 */
    uint16_t server_busy;        /* always 0 */
    uint16_t bus_char_overrun;   /* frames longer than RD_MB_MAX_ADU */
    uint16_t frame_gap;          /* frames with an intra-frame silence > t1.5 */
} rd_mb_counters;

/* Register access. Each returns 0 or an exception code (RD_MB_EX_*). Words are big-endian bytes. */
typedef struct rd_mb_handler {
    void *ctx;
    /* n (1..125) registers of `table` from `addr` into out[0 .. 2n-1] */
    uint8_t (*read)(void *ctx, uint8_t table, uint16_t addr, uint16_t n, uint8_t *out);
    /* n (1..123) holding registers from `addr`, all or nothing */
    uint8_t (*write)(void *ctx, uint16_t addr, uint16_t n, const uint8_t *data);
    /* FC 65: pdu[0] is the function code, pdu[1 .. dlen] its data; the response PDU is written in
     * place (at most RD_MB_MAX_ADU - 3 bytes), and all of pdu[0 .. RD_MB_MAX_ADU - 4] may be used
     * as scratch. Returns the response length, 0 for no response, or RD_MB_USER_EXCEPTION(code).
     * NULL: FC 65 is an illegal function. */
    uint16_t (*user)(void *ctx, uint8_t *pdu, uint16_t dlen);
} rd_mb_handler;

typedef struct rd_mb {
    uint8_t buf[RD_MB_MAX_ADU]; /* frame being received; then the response */
    uint16_t len;        /* bytes received in the current frame (saturates above the buffer) */
    uint16_t crc;        /* running CRC of the bytes received */
    uint32_t t_last;     /* arrival time of the last byte, µs */
    uint8_t gap;         /* current frame saw a silence > t1.5 */
    uint8_t address;     /* this server's address, 1..247 */
    uint8_t listen_only; /* FC 08 / 0x04 mode */
    uint32_t t_char;     /* one 11-bit character, µs */
    uint32_t t15, t35;   /* µs */
    rd_mb_counters cnt;
    rd_mb_handler h;
} rd_mb;

/* Set up for `address` at `baud` (bits per second). Counters start at 0. */
void rd_mb_init(rd_mb *m, uint8_t address, uint32_t baud, const rd_mb_handler *h);

/* 1 if a frame is in progress and `now_us` is at least one character + t3.5 after its last byte
 * arrived (then no byte that started within t3.5 of it can still be arriving). */
uint8_t rd_mb_ended(const rd_mb *m, uint32_t now_us);

/* 1 if a frame is in progress and a byte arriving at `t_us` proves it ended (silence >= t3.5). */
uint8_t rd_mb_ended_by(const rd_mb *m, uint32_t t_us);

/* Append one received byte (start a frame if none is in progress). */
void rd_mb_rx(rd_mb *m, uint8_t byte, uint32_t t_us);

/* Finish the frame in progress: check it, process it, reset the assembler. Returns the length of
 * the response now in m->buf (0: no response). The buffer stays valid until the next rd_mb_rx(). */
uint16_t rd_mb_end(rd_mb *m);

/* Process one complete frame (address .. CRC) already in m->buf[0 .. len-1]; as rd_mb_end(). */
uint16_t rd_mb_process(rd_mb *m, uint16_t len);

#endif
