/* mcp2515_regs.h - the MCP2515's SPI instructions and the registers this project uses (data sheet
 * §12, register map table 11-1): one table for the driver (mcp2515.c) and for beacon-avrsim's
 * model of the chip (firmware/sim/avrsim_can.c). */
#ifndef RD_AVR_MCP2515_REGS_H
#define RD_AVR_MCP2515_REGS_H

enum {
    I_RESET = 0xC0,
    I_READ = 0x03,
    I_WRITE = 0x02,
    I_BIT_MODIFY = 0x05,
    I_READ_STATUS = 0xA0,
    I_RX_STATUS = 0xB0,
    I_READ_RX0 = 0x90, /* from RXB0SIDH; | 0x02: RXB0D0; | 0x04: RXB1SIDH; | 0x06: RXB1D0 */
    I_LOAD_TX0 = 0x40, /* from TXB0SIDH; | 0x01: TXB0D0; TXB1: | 0x02, TXB2: | 0x04 */
    I_RTS = 0x80,      /* | 1 << buffer */
    R_CANSTAT = 0x0E,  /* and CANCTRL = 0x0F appear at every xE / xF */
    R_CANCTRL = 0x0F,
    R_CNF3 = 0x28,
    R_CNF2 = 0x29,
    R_CNF1 = 0x2A,
    R_CANINTE = 0x2B,
    R_CANINTF = 0x2C,
    R_EFLG = 0x2D,
    R_TXB0CTRL = 0x30, /* TXBn at 0x30 + 16 n */
    R_RXB0CTRL = 0x60,
    R_RXB1CTRL = 0x70,
    MODE_CONFIG = 0x80, /* CANCTRL / CANSTAT operation mode bits */
    MODE_NORMAL = 0x00
};

#endif
