/* main.c - ATmega328P port of the ringdot beacon.
 *
 * Timer1 runs free at clk/1 (one tick = 62.5 ns at 16 MHz). Its overflow interrupt extends the
 * 16-bit counter to 32 bits (edge ticks) and 48 bits (microsecond clock). The LED edges are made by
 * the output-compare hardware (ring = OC1A/PB1, dot = OC1B/PB2): for each edge the compare mode is
 * set to "set on match" or "clear on match", so the edge lands on its tick with zero jitter
 * whatever the interrupt latency. See README.md in this directory for the arming rules.
 *
 * USART0 receives into a ring buffer of (byte, microsecond timestamp) pairs drained by the main
 * loop into rd_app_rx(); frames are sent with RS-485 DE asserted before the first start bit and
 * released by the transmit-complete interrupt after the last stop bit. The CAN variant (RD_BUS_CAN)
 * has an MCP2515 on the SPI instead (mcp2515.h), read by the main loop into rd_app_can_rx(); its
 * main loop idles in sleep mode between interrupts, woken by the controller's /INT.
 */
#include <avr/boot.h>
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <stdint.h>

#include "app.h"
#include "board.h"
#include "edge_arm.h"
#ifdef RD_BUS_CAN
#include "mcp2515.h"
#endif
#include "handover.h"
#include "port.h"
#ifndef RD_BUS_CAN
#include "simnote.h"
#endif

#if RD_BOARD_CLOCK_HZ != 16000000UL
#error "the microsecond clock below assumes 16 ticks per microsecond"
#endif

#ifdef RD_BUS_CAN /* the CAN board moves the status LED off PB5 (SCK) */
#define STATUS_LED(reg) RD_PIN_CAN_STATUS_LED_##reg
#else
#define STATUS_LED(reg) RD_PIN_STATUS_LED_##reg
#endif

/* ---------------------------------------------------------------- reset cause, watchdog */

/* MCUSR as found at reset (optiboot clears MCUSR before starting the application; then 0). */
uint8_t rd_avr_reset_cause __attribute__((section(".noinit")));

/* Set by early_init.S in .init3: MCUSR is cleared and the watchdog stopped before anything else
 * runs, so a watchdog reset cannot turn into a reset loop. */

/* ---------------------------------------------------------------- time base */

/* Microseconds since start, wrapping at 2^32: the 48-bit tick count (overflows o, counter c)
 * divided by 16, without a 12-step shift loop (the receive interrupt and the main loop's locked
 * section stay short: compare interrupts wait for them). */
static inline uint32_t ticks_to_us(uint32_t o, uint16_t c) {
    uint32_t x = (o << 8) | (c >> 8); /* the 48-bit count >> 8, low 32 bits (byte moves) */
    return (x << 4) | ((uint8_t)c >> 4);
}

static uint32_t now_us(void) {
    uint32_t o;
    uint16_t c;
    uint8_t sreg = SREG;
    cli();
    rd_avr_now_parts(&o, &c);
    SREG = sreg;
    return ticks_to_us(o, c);
}

/* ---------------------------------------------------------------- application and LED edges */

static rd_app app;

rd_avr_item rd_avr_fetch_item(uint8_t ch) {
    rd_avr_item it;
    it.edge = rd_app_next_edge(&app, ch);
    it.edge.tick += RD_AVR_START_LEAD; /* program tick -> timer tick */
    it.run = 0;
    it.half = 0;
#ifndef RD_STUB_CORE /* the stand-in core (stub/) has no HF runs */
    if (rd_app_program(&app, ch)->hf_half <= RD_AVR_MAX_RUN_HALF)
        it.run = rd_app_take_hf_run(&app, ch, &it.half);
#endif
    return it;
}

/* ---------------------------------------------------------------- UART + RS-485 */
#ifdef RD_BUS_CAN
static void wait_tx_idle(void) {
    rd_mcp_flush();
}

/* The MCP2515's /INT falls when a frame arrives (it stays low while any waits): INT0 on the falling
 * edge only wakes the main loop, which reads the frames. */
ISR(INT0_vect) {}

static void can_wake_enable(void) {
    EICRA = _BV(ISC01); /* falling edge */
    EIFR = _BV(INTF0);
    EIMSK = _BV(INT0);
}

/* Idle sleep until the next interrupt: a frame (/INT), an LED compare or the Timer1 overflow (every
 * 4.1 ms, well inside the 30 ms watchdog). The pin is tested with interrupts off and SLEEP follows
 * SEI, which the AVR always executes before a pending interrupt, so a frame arriving in between
 * still wakes it. The CPU idles most of the time (less supply current; in simavr a sleeping core
 * skips to its next timer event, so many beacons simulate in real time on one host core). */
static void idle_until_interrupt(void) {
    cli();
    if (RD_PIN_CAN_INT_PIN & _BV(RD_PIN_CAN_INT_BIT)) {
        SMCR = _BV(SE); /* idle mode */
        sei();
        __asm__ volatile("sleep");
        SMCR = 0;
    }
    sei();
}
#else

#define RX_RING 64u /* power of two */
static volatile uint8_t rx_byte[RX_RING];
static volatile uint32_t rx_time[RX_RING];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_busy; /* DE asserted, waiting for transmit complete */
uint16_t rd_avr_rx_overruns;

#include "rs485_de.h"

/* Timestamp and UDR0 with interrupts disabled, then the rest with interrupts enabled (RXC is clear
 * once UDR0 has been read, and the next byte is a character time away): the LED compare interrupts
 * wait only for the first few dozen cycles. */
ISR(USART_RX_vect) {
    uint32_t o;
    uint16_t c;
    rd_avr_now_parts(&o, &c);
    uint8_t b = UDR0;
    sei();
    uint32_t t = ticks_to_us(o, c);
    uint8_t next = (uint8_t)((rx_head + 1u) & (RX_RING - 1u));
    if (next == rx_tail) {
        rd_avr_rx_overruns++;
        return;
    }
    rx_byte[rx_head] = b;
    rx_time[rx_head] = t;
    rx_head = next;
}

/* Last stop bit has left the shift register: release the bus. */
ISR(USART_TX_vect) {
    de_off();
    UCSR0B &= (uint8_t)~_BV(TXCIE0);
    tx_busy = 0;
}

static void wait_tx_idle(void) {
    while (tx_busy)
        wdt_reset();
}

static void port_uart_send(void *ctx, const uint8_t *data, uint16_t len) {
    (void)ctx;
    if (len == 0)
        return;
    wait_tx_idle();
    cli();
    tx_busy = 1;
    de_on();             /* before the first start bit */
    UCSR0A |= _BV(TXC0); /* clear a stale transmit-complete flag */
    sei();
    for (uint16_t i = 0; i < len; i++) {
        while (!(UCSR0A & _BV(UDRE0)))
            wdt_reset();
        cli();
        UDR0 = data[i];
        UCSR0A |= _BV(TXC0); /* TXC must report the end of the *last* byte */
        sei();
    }
    UCSR0B |= _BV(TXCIE0); /* released in USART_TX_vect */
}

static void port_uart_config(void *ctx, uint32_t baud, uint8_t parity) {
    (void)ctx;
    wait_tx_idle();
    /* Double speed mode: UBRR = round(f / (8 baud)) - 1; error <= 2.1 % at 115200 Bd. */
    uint16_t ubrr = (uint16_t)((RD_BOARD_CLOCK_HZ + 4u * baud) / (8u * baud) - 1u);
    uint8_t c = _BV(UCSZ01) | _BV(UCSZ00); /* 8 data bits */
    if (parity == 1)
        c |= _BV(UPM01) | _BV(UPM00);
    else if (parity == 2)
        c |= _BV(UPM01);
    else
        c |= _BV(USBS0); /* no parity: two stop bits (Modbus serial line spec) */
    /* TXEN stays on while reconfiguring (simavr 1.6 loses UDRE when TXEN is switched off), and
     * UBRR0 is written last (simavr derives its character time when UBRR0 is written). */
    UCSR0A = _BV(U2X0);
    UCSR0C = c;
    UBRR0 = ubrr;
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}
#endif /* RD_BUS_CAN */

/* ---------------------------------------------------------------- EEPROM, OSCCAL, reboot */

static uint8_t port_eeprom_read(void *ctx, uint16_t addr) {
    (void)ctx;
    while (EECR & _BV(EEPE))
        wdt_reset();
    return eeprom_read_byte((const uint8_t *)(uintptr_t)addr);
}

static void port_eeprom_write(void *ctx, uint16_t addr, uint8_t value) {
    (void)ctx;
    while (EECR & _BV(EEPE)) /* 3.4 ms per byte; edges keep running from their interrupts */
        wdt_reset();
    eeprom_update_byte((uint8_t *)(uintptr_t)addr, value);
}

static void port_set_osccal(void *ctx, uint8_t value) {
    (void)ctx;
    OSCCAL = value; /* the crystal board does not use the RC oscillator; harmless */
}

static void port_reboot(void *ctx) {
    (void)ctx;
    wait_tx_idle();
    wdt_enable(WDTO_15MS);
    for (;;) {
    }
}

/* The handover block lies over the application's first .data bytes: it is written last, with
 * interrupts off and the watchdog already running, and nothing reads memory after it. */
static void port_reboot_to_bootloader(void *ctx, uint8_t address) {
    (void)ctx;
    wait_tx_idle();
    cli();
    wdt_enable(WDTO_15MS);
    RD_BOOT_HANDOVER->magic = RD_BOOT_HANDOVER_MAGIC;
    RD_BOOT_HANDOVER->address = address;
    RD_BOOT_HANDOVER->address_inv = (uint8_t)~address;
    for (;;) {
    }
}

/* The signature row's lot number, wafer and die position (bytes 0x0E..0x17) are unique per chip:
 * the first eight bytes, with x and y folded into the last two. Used only when the flasher left
 * the EEPROM serial area blank (SPEC.md §8.7). */
static void port_read_serial(void *ctx, uint8_t out[8]) {
    (void)ctx;
    for (uint8_t i = 0; i < 8; i++)
        out[i] = boot_signature_byte_get(0x0Eu + i);
    out[6] ^= boot_signature_byte_get(0x16u);
    out[7] ^= boot_signature_byte_get(0x17u);
}

static const rd_port avr_port = {
    .ctx = 0,
    .eeprom_size = RD_BOARD_EEPROM_BYTES,
    .eeprom_read = port_eeprom_read,
    .eeprom_write = port_eeprom_write,
#ifdef RD_BUS_CAN
    .can_send = rd_mcp_send,
    .can_config = rd_mcp_config,
#else
    .uart_send = port_uart_send,
    .uart_config = port_uart_config,
#endif
    .set_osccal = port_set_osccal,
    .reboot = port_reboot,
    .reboot_to_bootloader = port_reboot_to_bootloader,
    .read_serial = port_read_serial,
};

/* ---------------------------------------------------------------- main */

int main(void) {
    RD_PIN_RING_DDR |= _BV(RD_PIN_RING_BIT);
    RD_PIN_DOT_DDR |= _BV(RD_PIN_DOT_BIT);
    STATUS_LED(DDR) |= _BV(STATUS_LED(BIT));
#ifndef RD_BUS_CAN
    de_off();
    RD_PIN_RS485_DE_DDR |= _BV(RD_PIN_RS485_DE_BIT);
    RD_PIN_UART_TX_PORT |= _BV(RD_PIN_UART_TX_BIT); /* idle-high TX before the USART takes it */
#endif

    /* Timer1 is stopped with TCNT1 = 0 after any reset; it is not written here (simavr 1.6 restarts
     * its internal counting on a TCNT1 write even with the clock stopped). */
    TCCR1A = 0;
    TCCR1B = 0;

    rd_app_init(&app, &avr_port);
#ifndef RD_BUS_CAN /* beacon-avrsim runs the RS-485 build: the CAN build sends no notes */
    rd_avr_sim_note_config(&app);
#endif
    /* Interrupt enables before the timer starts (global interrupts are still off): simavr 1.6
     * queues a compare interrupt only if its enable bit is set at the match. */
    TIMSK1 = _BV(OCIE1A) | _BV(OCIE1B) | _BV(TOIE1);
#ifdef RD_BUS_CAN
    can_wake_enable();
#endif
    rd_edge_start(); /* initial levels, then the timer starts at tick 0 */
    sei();
    wdt_enable(WDTO_30MS);

    uint8_t led_div = 0;
    for (;;) {
        wdt_reset();
#ifdef RD_BUS_CAN
        rd_can_frame f;
        while (rd_mcp_receive(&f))
            rd_app_can_rx(&app, &f);
#else
        while (rx_tail != rx_head) {
            uint8_t t = rx_tail;
            rd_app_rx(&app, rx_byte[t], rx_time[t]);
            rx_tail = (uint8_t)((t + 1u) & (RX_RING - 1u));
        }
#endif
        rd_app_poll(&app, now_us());
#ifndef RD_BUS_CAN
        if (rd_avr_sim_note_due(&app))
            rd_avr_sim_note_config(&app);
#endif
        if (++led_div == 0) /* status LED shows the main loop is alive */
            STATUS_LED(PIN) = _BV(STATUS_LED(BIT));
#ifdef RD_BUS_CAN
        idle_until_interrupt();
#endif
#ifdef RD_FAULT_INJECTION
        /* Test build only: the simulator writes this key to GPIOR2 to hang the main loop. */
        if (GPIOR2 == 0xDEu)
            for (;;) {
            }
#endif
    }
}
