/* avrsim_uart.c - USART0 <-> the pty (--uart-pty), with character timing on the wire.
 *
 * Host -> MCU: bytes read from the pty go onto the simulated wire one character time apart (start
 * bit to start bit, from the UBRR0/UCSR0A/UCSR0C the firmware wrote). MCU -> host: a byte reaches
 * the pty when its last stop bit has left (start = max(UDR write, previous end)). --reset-on-open
 * emulates the DTR auto-reset of an Arduino-style board: after the host opens the pty, an external
 * reset precedes its first byte (a pty has no DTR line). With --rs485 the transceiver is modelled:
 * a byte reaches the bus only when DE is driven from its start bit to its last stop bit (a byte
 * started without DE is lost; releasing DE early cuts the bytes still on the wire), and bytes from
 * the host travel at the bit rate the host set on the pty: a UART set to another rate (more than
 * 4 % off) gets framing errors, modelled as receiving nothing of them (an application at 19200 Bd
 * while the host talks to a bootloader at 115200 Bd).
 */
#include <termios.h>

#include <stdlib.h>

#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_irq.h"

#include "avrsim.h"
#include "pty.h"

static rh_pty pty = {.master_fd = -1};
static int host_was_attached;
static int reset_pending; /* the host opened the port: reset at its first byte */

static uint8_t rxq[65536];
static size_t rxq_head, rxq_tail; /* bytes from the host, waiting for the wire */
static uint64_t rx_next_cycle;    /* when the next start bit may begin */
static avr_irq_t *uart_in;

typedef struct tx_byte {
    uint64_t done; /* cycle at which its last stop bit has left */
    uint8_t b;
} tx_byte;
static tx_byte txq[4096];
static size_t txq_head, txq_tail;
static uint64_t tx_wire_free;
static int de_driven;         /* DE at its active level */
static unsigned wire_baud;    /* --rs485: the host's bit rate on the pty (0: unknown) */
static unsigned long rx_lost; /* --rs485: bytes at a rate the UART is not set to */
static unsigned long tx_lost; /* --rs485: bytes sent without DE */

/* One character on the wire, in CPU cycles, from the USART0 configuration. */
static uint64_t frame_cycles(void) {
    uint8_t c = avr->data[A_UCSR0C];
    unsigned ubrr = (unsigned)(avr->data[A_UBRR0L] | (avr->data[A_UBRR0H] & 0x0Fu) << 8);
    unsigned bit = (ubrr + 1u) * ((avr->data[A_UCSR0A] & 0x02u) ? 8u : 16u);
    unsigned data_bits = 5u + ((c >> 1) & 3u);
    unsigned parity = (c & 0x20u) ? 1u : 0u;
    unsigned stop = (c & 0x08u) ? 2u : 1u;
    return (uint64_t)bit * (1u + data_bits + parity + stop);
}

/* The bit rate the host set on the pty (termios on the master act on the slave). */
static unsigned pty_baud(void) {
    static const struct {
        speed_t code;
        unsigned baud;
    } rates[] = {{B9600, 9600},   {B19200, 19200},   {B38400, 38400},
                 {B57600, 57600}, {B115200, 115200}, {B230400, 230400}};
    struct termios t;
    if (pty.master_fd < 0 || tcgetattr(pty.master_fd, &t) != 0)
        return 0;
    speed_t s = cfgetospeed(&t);
    for (size_t i = 0; i < sizeof rates / sizeof rates[0]; i++)
        if (rates[i].code == s)
            return rates[i].baud;
    return 0;
}

static unsigned uart_baud(void) {
    unsigned ubrr = (unsigned)(avr->data[A_UBRR0L] | (avr->data[A_UBRR0H] & 0x0Fu) << 8);
    return (unsigned)(CLOCK_HZ / ((ubrr + 1u) * ((avr->data[A_UCSR0A] & 0x02u) ? 8u : 16u)));
}

/* A UART within 4 % of the wire's rate receives its bytes (unknown rate: assumed right). */
static int uart_hears(unsigned wire) {
    unsigned mine = uart_baud();
    return !wire || (mine * 100u >= wire * 96u && mine * 100u <= wire * 104u);
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    uint64_t start = avr->cycle > tx_wire_free ? avr->cycle : tx_wire_free;
    uint64_t done = start + frame_cycles();
    tx_wire_free = done;
    if (opt.rs485 && !de_driven) {
        tx_lost++;
        if (bus_log)
            fprintf(bus_log, "%llu tx-lost 0x%02x\n", (unsigned long long)avrsim_ns(avr->cycle),
                    value & 0xFFu);
        return;
    }
    if (bus_log)
        fprintf(bus_log, "%llu tx 0x%02x %llu %llu\n", (unsigned long long)avrsim_ns(avr->cycle),
                value & 0xFFu, (unsigned long long)avrsim_ns(start),
                (unsigned long long)avrsim_ns(done));
    size_t next = (txq_tail + 1) % (sizeof txq / sizeof txq[0]);
    if (next != txq_head) {
        txq[txq_tail] = (tx_byte){done, (uint8_t)value};
        txq_tail = next;
    }
}

static void on_de(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    static int last = -1;
    int v = (int)(value & 1u);
    if (bus_log && v != last)
        fprintf(bus_log, "%llu de %d\n", (unsigned long long)avrsim_ns(avr->cycle), v);
    last = v;
    de_driven = v == (RD_PIN_RS485_DE_ACTIVE_HIGH ? 1 : 0);
    if (opt.rs485 && !de_driven) /* the driver is off: bytes still on the wire are cut */
        while (txq_tail != txq_head) {
            size_t prev =
                (txq_tail + sizeof txq / sizeof txq[0] - 1) % (sizeof txq / sizeof txq[0]);
            if (txq[prev].done <= avr->cycle)
                break;
            txq_tail = prev;
            tx_lost++;
        }
}

void uart_inject_rx(void) {
    if (rxq_head == rxq_tail || avr->cycle < rx_next_cycle)
        return;
    if (reset_pending) {
        reset_pending = 0;
        hooks_external_reset();
        rx_next_cycle = avr->cycle + CLOCK_HZ / 1000u; /* the bootloader sets up its UART */
        return;
    }
    uint8_t b = rxq[rxq_head];
    rxq_head = (rxq_head + 1) % sizeof rxq;
    if (bus_log)
        fprintf(bus_log, "%llu rx 0x%02x\n", (unsigned long long)avrsim_ns(avr->cycle), b);
    avr_raise_irq(uart_in, b);
    rx_next_cycle = avr->cycle + frame_cycles();
}

void uart_service(void) {
    if (pty.master_fd < 0)
        return;
    int attached = rh_pty_host_attached(&pty);
    if (opt.rs485)
        wire_baud = attached ? pty_baud() : 0;
    if (!host_was_attached && attached && opt.reset_on_open)
        reset_pending = 1;
    if (!attached) {
        reset_pending = 0;
        rh_pty_restore_fresh(&pty);
    }
    host_was_attached = attached;
    if (attached) {
        uint8_t buf[512];
        for (;;) {
            size_t room = (rxq_head + sizeof rxq - rxq_tail - 1) % sizeof rxq;
            if (room == 0)
                break;
            ssize_t n = rh_pty_read(&pty, buf, room < sizeof buf ? room : sizeof buf);
            if (n <= 0)
                break;
            if (opt.rs485 && !uart_hears(wire_baud)) { /* framing errors: nothing received */
                rx_lost += (unsigned long)n;
                if (bus_log)
                    fprintf(bus_log, "%llu rx-lost %zd at %u Bd\n",
                            (unsigned long long)avrsim_ns(avr->cycle), n, wire_baud);
                continue;
            }
            for (ssize_t i = 0; i < n; i++) {
                rxq[rxq_tail] = buf[i];
                rxq_tail = (rxq_tail + 1) % sizeof rxq;
            }
        }
    }
    while (txq_head != txq_tail && txq[txq_head].done <= avr->cycle) {
        if (attached && rh_pty_write(&pty, &txq[txq_head].b, 1) == 0)
            break; /* the pty is full: try again next slice */
        txq_head = (txq_head + 1) % (sizeof txq / sizeof txq[0]);
    }
}

void uart_attach(void) {
    uint32_t flags = 0; /* no console echo, no polling sleeps */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_uart_out, NULL);
    avr_irq_register_notify(
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(RD_PIN_RS485_DE_LETTER), RD_PIN_RS485_DE_BIT),
        on_de, NULL);
    if (opt.common.uart_pty) {
        if (rh_pty_open(&pty, PROG, 0) != 0)
            exit(1);
        rh_pty_announce(&pty);
    }
}
