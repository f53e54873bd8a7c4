/* avrsim_can.c - `beacon-avrsim --can`: the CAN board's MCP2515 on the SPI, modelled at the level
 * of its SPI instructions and registers (MCP2515 data sheet §12, register map table 11-1), and
 * the host's USB-CAN adapter speaking SLCAN on the pty (harness/slcan.h; first stdout line
 * 'slcan: /dev/pts/N'). The bus has two nodes: this beacon and the host.
 *
 * Modelled: RESET, READ, WRITE, BIT MODIFY, READ STATUS, READ RX BUFFER (the RXnIF flag clears at
 * /CS high), LOAD TX BUFFER, RTS; CANCTRL's requested mode shows in CANSTAT at once; a frame
 * requested with RTS reaches the host at once (the host acknowledges everything) and sets TXnIF;
 * received frames go to RXB0, or RXB1 when RXB0 is full and BUKT is set, else they are lost
 * (EFLG RX0OVR/RX1OVR). Frames pass only while the controller is in normal mode at the host's
 * bit rate (from CNF1..3 and the board's oscillator); until then nobody acknowledges the host's
 * frames and they wait, as an adapter retransmits them. Filters and masks are not modelled: the
 * firmware receives everything (RXM = 11) and filters in software.
 *
 * /INT follows CANINTF & CANINTE; the firmware's main loop sleeps until it falls. With
 * --can-bus-fd (a beacon of `--can --count N`, started by avrsim_bus.c) the controller is not
 * behind a pty: frames, the bit rate and the granted simulated time come over the lock-step link
 * (can_link_msg in avrsim.h), and transmitted frames go back over it.
 */
#include <errno.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

#include "avr_ioport.h"
#include "avr_spi.h"
#include "sim_irq.h"
#include "sim_time.h"

#include "avrsim.h"
#include "mcp2515_regs.h"
#include "pty.h"
#include "slcan.h"

/* SPI transaction states */
enum { S_IDLE, S_CMD, S_ADDR, S_READ, S_WRITE, S_MASK, S_MODIFY, S_STATUS, S_DONE };

static uint8_t reg[128];
static avr_irq_t *int_pin; /* /INT: low while CANINTF & CANINTE */
static int state;
static uint8_t cmd, addr, mask, rx_read; /* rx_read: 1 + buffer of a READ RX BUFFER */
static int selected;
static avr_irq_t *spi_in;
static rh_pty pty = {.master_fd = -1};
static rh_slcan slcan;
static unsigned long frames_in, frames_out, frames_lost;

/* /INT follows the enabled interrupt flags (data sheet §7); the firmware sleeps until it falls. */
static void update_int(void) {
    if (int_pin)
        avr_raise_irq(int_pin, (reg[R_CANINTE] & reg[R_CANINTF]) ? 0u : 1u);
}

static void reset_registers(void) {
    memset(reg, 0, sizeof reg);
    reg[R_CANCTRL] = 0x87; /* configuration mode, one-shot off, CLKOUT on */
    reg[R_CANSTAT] = 0x80;
    for (uint8_t i = 0; i < 8; i++) { /* CANSTAT and CANCTRL appear at every xE/xF */
        reg[(uint8_t)(i * 16u + 0x0Eu)] = reg[R_CANSTAT];
        reg[(uint8_t)(i * 16u + 0x0Fu)] = reg[R_CANCTRL];
    }
}

/* The controller's bit rate from CNF1..3 (0: not a valid timing). */
static uint32_t bitrate(void) {
    uint32_t brp = (reg[R_CNF1] & 0x3Fu) + 1u;
    uint32_t prseg = (reg[R_CNF2] & 7u) + 1u, ps1 = ((reg[R_CNF2] >> 3) & 7u) + 1u;
    uint32_t ps2 = (reg[R_CNF2] & 0x80u) ? (reg[R_CNF3] & 7u) + 1u : ps1;
    uint32_t tq = 1u + prseg + ps1 + ps2;
    uint32_t div = 2u * brp * tq;
    return RD_BOARD_CAN_OSC_HZ % div ? 0 : RD_BOARD_CAN_OSC_HZ / div;
}

static int on_bus(void) {
    return (reg[R_CANSTAT] & 0xE0u) == 0 && slcan.open && bitrate() == slcan.bitrate;
}

static void write_reg(uint8_t a, uint8_t v) {
    a &= 0x7Fu;
    if ((a & 0x0Fu) == 0x0Fu) { /* CANCTRL: the requested mode is the mode at once */
        for (uint8_t i = 0; i < 8; i++) {
            reg[(uint8_t)(i * 16u + 0x0Fu)] = v;
            uint8_t st = (uint8_t)((reg[(uint8_t)(i * 16u + 0x0Eu)] & 0x1Fu) | (v & 0xE0u));
            reg[(uint8_t)(i * 16u + 0x0Eu)] = st;
        }
        return;
    }
    if ((a & 0x0Fu) == 0x0Eu)
        return; /* CANSTAT is read-only */
    reg[a] = v;
}

static uint8_t status_byte(void) {
    uint8_t f = reg[R_CANINTF], s = 0;
    s |= (uint8_t)(f & 0x03u);                        /* RX0IF, RX1IF */
    s |= (uint8_t)((reg[0x30] & 0x08u) ? 0x04u : 0u); /* TXB0REQ */
    s |= (uint8_t)((f & 0x04u) ? 0x08u : 0u);         /* TX0IF */
    s |= (uint8_t)((reg[0x40] & 0x08u) ? 0x10u : 0u);
    s |= (uint8_t)((f & 0x08u) ? 0x20u : 0u);
    s |= (uint8_t)((reg[0x50] & 0x08u) ? 0x40u : 0u);
    s |= (uint8_t)((f & 0x10u) ? 0x80u : 0u);
    return s;
}

/* TXBn requested: the frame goes to the host now (the host acknowledges every frame). */
static void transmit(uint8_t n) {
    uint8_t base = (uint8_t)(R_TXB0CTRL + 16u * n);
    if (!on_bus())
        return; /* stays pending, as on a bus nobody acknowledges */
    rd_can_frame f;
    f.id = (uint16_t)(((uint16_t)reg[base + 1] << 3) | (reg[base + 2] >> 5));
    f.rtr = (uint8_t)((reg[base + 5] >> 6) & 1u);
    f.dlc = (uint8_t)(reg[base + 5] & 0x0Fu);
    if (f.dlc > 8)
        f.dlc = 8;
    memcpy(f.data, &reg[base + 6], 8);
    reg[base] &= (uint8_t)~0x08u;            /* TXREQ done */
    reg[R_CANINTF] |= (uint8_t)(0x04u << n); /* TXnIF */
    if (!(reg[base + 2] & 0x08u)) {          /* standard frames only on this bus */
        if (opt.can_bus_fd >= 0) {
            can_link_msg m = {.kind = CAN_LINK_SENT, .cycle = avr->cycle, .frame = f};
            send(opt.can_bus_fd, &m, sizeof m, MSG_NOSIGNAL);
        } else {
            char text[32];
            rh_pty_write(&pty, text, rh_slcan_format(&f, text));
        }
        frames_out++;
    }
}

static void retry_pending(void) {
    for (uint8_t n = 0; n < 3; n++)
        if (reg[R_TXB0CTRL + 16u * n] & 0x08u)
            transmit(n);
}

/* One byte the MCU clocks out with /CS low; returns what the MCP2515 shifts out on MISO during
 * that same transfer, which depends only on the bytes before it (the answer to an instruction
 * comes in the transfers after it). */
static uint8_t spi_byte(uint8_t b) {
    switch (state) {
    case S_CMD:
        cmd = b;
        if (b == I_RESET) {
            reset_registers();
            state = S_DONE;
        } else if (b == I_READ || b == I_WRITE || b == I_BIT_MODIFY) {
            state = S_ADDR;
        } else if (b == I_READ_STATUS || b == I_RX_STATUS) {
            state = S_STATUS;
        } else if ((b & 0xF9u) == I_READ_RX0) { /* READ RX BUFFER n: 0x90 | n << 1 */
            uint8_t n = (uint8_t)((b >> 1) & 3u);
            addr = (uint8_t)((n & 2u ? R_RXB1CTRL : R_RXB0CTRL) + (n & 1u ? 6u : 1u));
            rx_read = (uint8_t)(1u + (n >> 1));
            state = S_READ;
        } else if ((b & 0xF8u) == I_LOAD_TX0) { /* LOAD TX BUFFER abc */
            uint8_t n = (uint8_t)((b >> 1) & 3u);
            addr = (uint8_t)(R_TXB0CTRL + 16u * n + ((b & 1u) ? 6u : 1u));
            state = S_WRITE;
        } else if ((b & 0xF8u) == I_RTS) { /* RTS */
            for (uint8_t n = 0; n < 3; n++)
                if (b & (1u << n)) {
                    reg[R_TXB0CTRL + 16u * n] |= 0x08u;
                    transmit(n);
                }
            state = S_DONE;
        } else
            state = S_DONE;
        return 0;
    case S_ADDR:
        addr = (uint8_t)(b & 0x7Fu);
        state = cmd == I_READ ? S_READ : cmd == I_WRITE ? S_WRITE : S_MASK;
        return 0;
    case S_READ: {
        uint8_t v = reg[addr];
        addr = (uint8_t)((addr + 1u) & 0x7Fu);
        return v;
    }
    case S_WRITE:
        write_reg(addr, b);
        addr = (uint8_t)((addr + 1u) & 0x7Fu);
        return 0;
    case S_MASK:
        mask = b;
        state = S_MODIFY;
        return 0;
    case S_MODIFY:
        write_reg(addr, (uint8_t)((reg[addr] & ~mask) | (b & mask)));
        state = S_DONE;
        return 0;
    case S_STATUS:
        return cmd == I_READ_STATUS ? status_byte() : 0;
    default:
        return 0;
    }
}

static void on_spi_output(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    uint8_t reply = selected ? spi_byte((uint8_t)value) : 0xFFu;
    avr_raise_irq(spi_in, reply);
}

/* simavr 1.6 completes every SPI byte 100 us after the SPDR write, whatever the clock (its
 * source: "should be speed dependent"); at the board's f/2 a byte takes 8 SCK periods = 16 CPU
 * cycles, so a frame read took 1.7 ms instead of 20 us and a burst of frames overran the two
 * receive buffers. This second SPDR write hook (simavr chains them, its own runs first) finds the
 * byte-done timer simavr just set, by its due cycle, and moves it to the real byte time. */
static avr_cycle_timer_t spi_done_fn;
static void *spi_done_param;

static void on_spdr_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)addr, (void)v, (void)param;
    if (!spi_done_fn) {
        avr_cycle_count_t due = a->cycle + avr_usec_to_cycles(a, 100);
        for (avr_cycle_timer_slot_p t = a->cycle_timers.timer; t; t = t->next)
            if (t->when == due) {
                spi_done_fn = t->timer;
                spi_done_param = t->param;
            }
        if (!spi_done_fn) { /* another simavr: its own SPI timing stays */
            static int warned;
            if (!warned++)
                fprintf(stderr, "%s: simavr's SPI byte timer not found; SPI at simavr's pace\n",
                        PROG);
            return;
        }
    }
    static const uint8_t divisor[4] = {4, 16, 64, 128};
    uint32_t div = divisor[a->data[A_SPCR] & 3u];
    if (a->data[A_SPSR] & 1u) /* SPI2X */
        div /= 2u;
    avr_cycle_timer_cancel(a, spi_done_fn, spi_done_param);
    avr_cycle_timer_register(a, 8u * div, spi_done_fn, spi_done_param);
}

static void on_cs(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    if (!value && !selected) {
        selected = 1;
        state = S_CMD;
        rx_read = 0;
    } else if (value && selected) {
        selected = 0;
        if (rx_read) /* READ RX BUFFER clears its RXnIF when /CS goes high */
            reg[R_CANINTF] &= (uint8_t) ~(rx_read == 1 ? 0x01u : 0x02u);
        state = S_IDLE;
        retry_pending();
        update_int();
    }
}

/* Frames from the host not yet acknowledged: while the controller is not on the bus (still in
 * configuration mode after reset, or at another bit rate) nobody acknowledges them, and the
 * adapter retransmits, as on a real bus. */
#define HOST_QUEUE 64u
static rd_can_frame host_q[HOST_QUEUE];
static unsigned host_head, host_tail;

/* A frame from the host into a receive buffer (or lost when both are full). */
static void receive(const rd_can_frame *f) {
    frames_in++;
    uint8_t base;
    if (!(reg[R_CANINTF] & 0x01u)) {
        base = R_RXB0CTRL;
        reg[R_CANINTF] |= 0x01u;
    } else if ((reg[R_RXB0CTRL] & 0x04u) && !(reg[R_CANINTF] & 0x02u)) {
        base = R_RXB1CTRL;
        reg[R_CANINTF] |= 0x02u;
    } else {
        reg[R_EFLG] |= (reg[R_RXB0CTRL] & 0x04u) ? 0x80u : 0x40u;
        frames_lost++;
        return;
    }
    reg[base + 1] = (uint8_t)(f->id >> 3);
    reg[base + 2] = (uint8_t)((f->id << 5) | (f->rtr ? 0x10u : 0u));
    reg[base + 3] = reg[base + 4] = 0;
    reg[base + 5] = (uint8_t)((f->rtr ? 0x40u : 0u) | f->dlc);
    memcpy(&reg[base + 6], f->data, 8);
    update_int();
}

static void host_reply(void *ctx, const char *text, size_t n) {
    (void)ctx;
    rh_pty_write(&pty, text, n);
}

static uint64_t next_rx_cycle; /* the wire is busy with the previous frame until then */

static void deliver_host_frames(void);

/* A cycle timer at the end of the frame on the wire: the sleeping core does not skip past it. */
static avr_cycle_count_t on_wire_free(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)a, (void)when, (void)param;
    deliver_host_frames();
    return 0;
}

/* Host frames reach the controller one frame time apart (with worst-case bit stuffing), as they
 * would arrive on the wire, so the firmware drains its two buffers between them. */
static void deliver_host_frames(void) {
    if (host_head == host_tail || !on_bus())
        return;
    if (avr->cycle < next_rx_cycle) {
        avr_cycle_timer_register(avr, next_rx_cycle - avr->cycle, on_wire_free, NULL);
        return;
    }
    const rd_can_frame *f = &host_q[host_head++ % HOST_QUEUE];
    uint32_t bits = 34u + 8u * f->dlc;
    bits += (bits - 1u) / 4u + 13u;
    next_rx_cycle = avr->cycle + (uint64_t)bits * CLOCK_HZ / slcan.bitrate;
    receive(f);
    if (host_head != host_tail)
        avr_cycle_timer_register(avr, next_rx_cycle - avr->cycle, on_wire_free, NULL);
}

void can_inject_rx(void) {
    if (host_head != host_tail)
        deliver_host_frames();
}

static void host_send(void *ctx, const rd_can_frame *f) {
    (void)ctx;
    if (host_tail - host_head < HOST_QUEUE)
        host_q[host_tail++ % HOST_QUEUE] = *f;
    deliver_host_frames();
}

static void host_bitrate(void *ctx, uint32_t rate) {
    (void)ctx;
    (void)rate; /* rh_slcan keeps it: on_bus() compares */
}

void can_attach(void) {
    reset_registers();
    rh_slcan_init(&slcan, RD_BOARD_CAN_BITRATE);
    /* the ATmega328P's only SPI has no name (simavr's AVR_SPI_DECLARE): 0 */
    spi_in = avr_io_getirq(avr, AVR_IOCTL_SPI_GETIRQ(0), SPI_IRQ_INPUT);
    avr_register_io_write(avr, A_SPDR, on_spdr_write, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_SPI_GETIRQ(0), SPI_IRQ_OUTPUT),
                            on_spi_output, NULL);
    avr_irq_register_notify(
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(RD_PIN_CAN_CS_LETTER), RD_PIN_CAN_CS_BIT), on_cs,
        NULL);
    int_pin =
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(RD_PIN_CAN_INT_LETTER), RD_PIN_CAN_INT_BIT);
    update_int();
    if (opt.can_bus_fd >= 0) {
        printf("can-bus: ready\n"); /* the bus process waits for this line */
        fflush(stdout);
        return;
    }
    if (rh_pty_open(&pty, PROG, 1) != 0)
        exit(1);
    printf("slcan: %s\n", pty.slave_name);
    fflush(stdout);
}

uint64_t can_link_grant(volatile sig_atomic_t *stop) {
    for (;;) {
        if (*stop)
            return 0;
        struct pollfd p = {.fd = opt.can_bus_fd, .events = POLLIN};
        if (poll(&p, 1, 100) <= 0)
            continue; /* a signal or a quiet bus: look at *stop again */
        can_link_msg m;
        ssize_t n = recv(opt.can_bus_fd, &m, sizeof m, 0);
        if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN))
            return 0; /* the bus process is gone */
        if (n != (ssize_t)sizeof m)
            continue;
        if (m.kind == CAN_LINK_GRANT)
            return m.cycle;
        if (m.kind == CAN_LINK_BITRATE) {
            slcan.bitrate = m.bitrate;
            slcan.open = m.bitrate != 0;
        } else if (m.kind == CAN_LINK_FRAME && host_tail - host_head < HOST_QUEUE) {
            host_q[host_tail++ % HOST_QUEUE] = m.frame;
        }
    }
}

void can_service(void) {
    if (opt.can_bus_fd >= 0) { /* the slice's frames went out as they were sent */
        deliver_host_frames();
        retry_pending();
        can_link_msg m = {.kind = CAN_LINK_REACHED, .cycle = avr->cycle};
        send(opt.can_bus_fd, &m, sizeof m, MSG_NOSIGNAL);
        return;
    }
    uint8_t buf[512];
    ssize_t n;
    rh_slcan_io io = {NULL, host_reply, host_send, host_bitrate};
    while ((n = rh_pty_read(&pty, buf, sizeof buf)) > 0)
        rh_slcan_input(&slcan, buf, (size_t)n, &io);
    deliver_host_frames();
    retry_pending();
}

void can_finish(void) {
    if (!opt.quiet && opt.can_bus_fd < 0)
        fprintf(stderr,
                "%s: CAN frames %lu from the host, %lu to it, %lu lost (both buffers full); "
                "controller %s at %lu bit/s, adapter %s at %lu bit/s\n",
                PROG, frames_in, frames_out, frames_lost,
                (reg[R_CANSTAT] & 0xE0u) ? "not in normal mode" : "in normal mode",
                (unsigned long)bitrate(), slcan.open ? "open" : "closed",
                (unsigned long)slcan.bitrate);
    rh_pty_close(&pty);
}
