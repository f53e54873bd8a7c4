/* commission.h - the one commissioning API the application uses: Modbus RTU server + register
 * table + config store (SPEC.md §7, §8). No allocation; the whole state is in rd_comm.
 *
 *   rd_comm_init()  loads the saved config (or the factory defaults) into *live, sets the UART
 *                   (baud, parity from that config) and the oscillator trim (osccal != 65535).
 *   rd_comm_rx()    every received byte with its arrival time (end of stop bit, µs, wrapping).
 *   rd_comm_poll()  call often (well below t3.5, e.g. every main loop pass): completes frames after
 *                   t3.5, answers through port->uart_send, runs commands; returns RD_EV_* bits.
 * Call rx and poll from the same context (the main loop; the port queues bytes from its ISR).
 *
 * Events: RD_EV_APPLY - *live now holds the validated staged config (switch at the next packet
 * boundary); RD_EV_IDENTIFY - show the identify pattern for rd_comm_identify_seconds() s;
 * RD_EV_REBOOT - the response to command=reboot has been handed to uart_send: let it finish
 * transmitting, then call port->reboot(). modbus_address, baud and parity are taken from the
 * config at init only, so a change of them takes effect after save + reboot.
 */
#ifndef RD_COMMISSION_H
#define RD_COMMISSION_H

#include <stdint.h>

#include "config_store.h"
#include "modbus_rtu.h"
#include "port.h"
#include "regs.h"

typedef struct rd_comm {
    rd_mb mb;
    rd_regs regs;
    rd_store store;
    const rd_port *port;
    uint32_t last_poll_us; /* time of the previous poll */
    uint32_t sub_us;       /* µs not yet counted into uptime */
    uint32_t uptime_s;
    uint8_t polled; /* last_poll_us is valid */
    uint8_t events; /* RD_EV_* not yet returned */
} rd_comm;

void rd_comm_init(rd_comm *c, const rd_port *port, rd_config *live);
void rd_comm_rx(rd_comm *c, uint8_t byte, uint32_t t_us);
uint8_t rd_comm_poll(rd_comm *c, uint32_t now_us);
uint16_t rd_comm_identify_seconds(const rd_comm *c);
void rd_comm_set_status(rd_comm *c, uint16_t app_status_bits);

#endif
