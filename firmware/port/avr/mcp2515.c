/* mcp2515.c - MCP2515 CAN controller on the SPI (see mcp2515.h). */
#include "mcp2515.h"

#include <avr/io.h>
#include <avr/wdt.h>

#include "board.h"
#include "mcp2515_regs.h"

#define TX_WAIT_LOOPS 20000u /* about 10 ms of polling: > 30 frame times at 125 kbit/s */

static inline void cs_low(void) {
    RD_PIN_CAN_CS_PORT &= (uint8_t)~_BV(RD_PIN_CAN_CS_BIT);
}

static inline void cs_high(void) {
    RD_PIN_CAN_CS_PORT |= _BV(RD_PIN_CAN_CS_BIT);
}

static uint8_t spi(uint8_t b) {
    SPDR = b;
    while (!(SPSR & _BV(SPIF))) {
    }
    return SPDR;
}

static void write_reg(uint8_t reg, uint8_t v) {
    cs_low();
    spi(I_WRITE);
    spi(reg);
    spi(v);
    cs_high();
}

static uint8_t read_reg(uint8_t reg) {
    cs_low();
    spi(I_READ);
    spi(reg);
    uint8_t v = spi(0);
    cs_high();
    return v;
}

static uint8_t read_status(void) {
    cs_low();
    spi(I_READ_STATUS);
    uint8_t v = spi(0);
    cs_high();
    return v;
}

/* CNF1..3 for `bitrate`; 0 if the oscillator cannot make it. */
static uint8_t timing(uint32_t bitrate, uint8_t cnf[3]) {
    for (uint8_t tq = 16; tq >= 8; tq = (uint8_t)(tq - 8u)) {
        uint32_t div = 2u * bitrate * tq;
        if (RD_BOARD_CAN_OSC_HZ % div || RD_BOARD_CAN_OSC_HZ / div > 64u)
            continue;
        uint8_t brp = (uint8_t)(RD_BOARD_CAN_OSC_HZ / div - 1u);
        /* sync 1 + prop + ps1 + ps2 = tq */
        uint8_t prop = tq == 16 ? 5 : 1, ps1 = tq == 16 ? 8 : 4, ps2 = tq == 16 ? 2 : 2;
        cnf[0] = brp;                                                /* SJW = 1 Tq */
        cnf[1] = (uint8_t)(0x80u | ((ps1 - 1u) << 3) | (prop - 1u)); /* BTLMODE: PS2 from CNF3 */
        cnf[2] = (uint8_t)(ps2 - 1u);
        return 1;
    }
    return 0;
}

static uint8_t set_mode(uint8_t mode) {
    write_reg(R_CANCTRL, mode);
    for (uint16_t i = 0; i < 1000u; i++)
        if ((read_reg(R_CANSTAT) & 0xE0u) == mode)
            return 0;
    return 1;
}

uint8_t rd_mcp_init(uint32_t bitrate) {
    RD_PIN_CAN_CS_DDR |= _BV(RD_PIN_CAN_CS_BIT);
    cs_high();
    RD_PIN_CAN_SCK_DDR |= _BV(RD_PIN_CAN_SCK_BIT);
    RD_PIN_CAN_MOSI_DDR |= _BV(RD_PIN_CAN_MOSI_BIT);
    RD_PIN_CAN_INT_PORT |= _BV(RD_PIN_CAN_INT_BIT); /* pull-up on /INT */
    SPCR = _BV(SPE) | _BV(MSTR);                    /* mode 0,0 */
    SPSR = _BV(SPI2X); /* f/2 = 8 MHz: the MCP2515 takes up to 10 MHz */
    cs_low();
    spi(I_RESET);
    cs_high();
    for (volatile uint16_t i = 0; i < 2000u; i++) { /* oscillator start-up after reset */
    }
    uint8_t cnf[3];
    if (!timing(bitrate, cnf) && !timing(RD_BOARD_CAN_BITRATE, cnf))
        return 1;
    if (set_mode(MODE_CONFIG))
        return 1;
    write_reg(R_CNF1, cnf[0]);
    write_reg(R_CNF2, cnf[1]);
    write_reg(R_CNF3, cnf[2]);
    write_reg(R_RXB0CTRL, 0x64); /* any frame (RXM = 11), roll over into RXB1 */
    write_reg(R_RXB1CTRL, 0x60);
    write_reg(R_CANINTE, 0x03); /* /INT on RX0IF | RX1IF */
    return set_mode(MODE_NORMAL);
}

void rd_mcp_config(void *ctx, uint32_t bitrate) {
    (void)ctx;
    if (SPCR & _BV(SPE)) /* a running controller: let queued frames leave at the old rate */
        rd_mcp_flush();
    rd_mcp_init(bitrate);
}

/* Reads a waiting frame into *f: 1 if it is a standard frame; 0 if none waits or it was
 * extended (then it is dropped). */
static uint8_t read_frame(rd_can_frame *f) {
    uint8_t st = read_status();
    if (!(st & 0x03u))
        return 0;
    cs_low();
    spi((st & 0x01u) ? I_READ_RX0 : (uint8_t)(I_READ_RX0 | 0x04u)); /* clears RXnIF at /CS high */
    uint8_t sidh = spi(0), sidl = spi(0);
    spi(0); /* EID8, EID0 */
    spi(0);
    uint8_t dlc = spi(0);
    f->id = (uint16_t)(((uint16_t)sidh << 3) | (sidl >> 5));
    f->rtr = (uint8_t)((sidl & 0x10u) ? 1u : 0u); /* SRR: standard remote frame */
    f->dlc = (uint8_t)((dlc & 0x0Fu) > 8u ? 8u : (dlc & 0x0Fu));
    for (uint8_t i = 0; i < 8; i++)
        f->data[i] = spi(0);
    cs_high();
    return (uint8_t) !(sidl & 0x08u); /* IDE: extended */
}

uint8_t rd_mcp_receive(rd_can_frame *f) {
    for (;;) { /* an extended frame is not for this node: skip it */
        if (read_frame(f))
            return 1;
        if (!(read_status() & 0x03u))
            return 0;
    }
}

void rd_mcp_send(void *ctx, const rd_can_frame *f) {
    (void)ctx;
    static const uint8_t pending[3] = {0x04, 0x10, 0x40}; /* TXBnREQ in READ STATUS */
    for (uint16_t n = 0; n < TX_WAIT_LOOPS; n++) {
        uint8_t st = read_status();
        for (uint8_t b = 0; b < 3; b++) {
            if (st & pending[b])
                continue;
            cs_low();
            spi((uint8_t)(I_LOAD_TX0 | (b << 1)));
            spi((uint8_t)(f->id >> 3));
            spi((uint8_t)(f->id << 5));
            spi(0);
            spi(0);
            spi((uint8_t)((f->rtr ? 0x40u : 0u) | f->dlc));
            for (uint8_t i = 0; i < f->dlc; i++)
                spi(f->data[i]);
            cs_high();
            cs_low();
            spi((uint8_t)(I_RTS | (1u << b)));
            cs_high();
            return;
        }
        wdt_reset();
    }
    /* every buffer pending for 10 ms: nobody acknowledges (alone on the bus, or bus-off) */
}

void rd_mcp_flush(void) {
    for (uint16_t n = 0; n < TX_WAIT_LOOPS && (read_status() & 0x54u); n++)
        wdt_reset();
}
