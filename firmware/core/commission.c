/* commission.c - glue of Modbus server, register table and config store, see commission.h. */
#include "commission.h"

#include "serial_ops.h"

void rd_comm_init(rd_comm *c, const rd_port *port, rd_config *live) {
    c->port = port;
    uint8_t slot = rd_store_load(&c->store, port, live);
    rd_regs_init(&c->regs, live, port, &c->store, &c->mb, (uint8_t)(slot != RD_STORE_NONE));
    rd_mb_handler h = {&c->regs, rd_regs_read, rd_regs_write, rd_serial_ops};
    uint32_t baud = (uint32_t)live->baud * 100u;
    rd_mb_init(&c->mb, live->modbus_address, baud, &h);
    c->last_poll_us = 0;
    c->sub_us = 0;
    c->uptime_s = 0;
    c->polled = 0;
    c->events = 0;
    if (port->uart_config)
        port->uart_config(port->ctx, baud, live->parity);
    if (live->osccal <= 0xFFu && port->set_osccal)
        port->set_osccal(port->ctx, (uint8_t)live->osccal);
}

static void finish_frame(rd_comm *c) {
    uint16_t n = rd_mb_end(&c->mb);
    if (n && c->port->uart_send)
        c->port->uart_send(c->port->ctx, c->mb.buf, n);
    c->events |= rd_regs_take_events(&c->regs);
}

void rd_comm_rx(rd_comm *c, uint8_t byte, uint32_t t_us) {
    if (rd_mb_ended_by(&c->mb, t_us))
        finish_frame(c); /* the poll came too late to end the previous frame */
    rd_mb_rx(&c->mb, byte, t_us);
}

uint8_t rd_comm_poll(rd_comm *c, uint32_t now_us) {
    int32_t d = (int32_t)(now_us - c->last_poll_us);
    if (!c->polled || d >= 0) { /* a clock that steps back is ignored, never counted as 71 min */
        if (c->polled)
            c->sub_us += (uint32_t)d;
        while (c->sub_us >= 1000000ul) {
            c->sub_us -= 1000000ul;
            c->uptime_s++;
        }
        c->polled = 1;
        c->last_poll_us = now_us;
    }
    rd_regs_tick(&c->regs, c->uptime_s);
    if (rd_mb_ended(&c->mb, now_us))
        finish_frame(c);
    uint8_t ev = c->events;
    c->events = 0;
    return ev;
}

uint16_t rd_comm_identify_seconds(const rd_comm *c) {
    return c->regs.identify_seconds;
}

void rd_comm_set_status(rd_comm *c, uint16_t app_status_bits) {
    c->regs.app_status = app_status_bits;
}
