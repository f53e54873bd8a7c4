/* mcp2515.h - the CAN variant's controller: a Microchip MCP2515 on the ATmega328P's SPI
 * (board.yaml `can`: oscillator, default bit rate, pins /CS and /INT).
 *
 * Standard frames only. Receive: both buffers take every standard frame (the node filters by
 * COB-ID in software, canopen.c); /INT (PD2) wakes the sleeping main loop, which drains them
 * with READ STATUS and READ RX BUFFER. Transmit:
 * the three transmit buffers, in order; when all are pending the caller waits a bounded time
 * (frames not acknowledged for that long are dropped: the node may be alone or bus-off).
 * Bit timing (MCP2515 data sheet §5): 16 time quanta per bit where the oscillator allows it
 * (sample point 87.5 %), else 8 (75 %); 8 and 16 MHz give 125, 250 and 500 kbit/s exactly.
 */
#ifndef RD_AVR_MCP2515_H
#define RD_AVR_MCP2515_H

#include <stdint.h>

#include "port.h"

/* Reset the controller and start it at `bitrate` (normal mode). 0, or 1 if it does not answer. */
uint8_t rd_mcp_init(uint32_t bitrate);

/* rd_port callbacks */
void rd_mcp_send(void *ctx, const rd_can_frame *f);
void rd_mcp_config(void *ctx, uint32_t bitrate);

/* One received frame into *f: 1, or 0 if none is waiting. */
uint8_t rd_mcp_receive(rd_can_frame *f);

/* Wait until every queued frame has left (or the wait bound ran out). */
void rd_mcp_flush(void);

#endif
