/* rs485_de.h - the RS-485 transceiver's driver-enable pin, shared by the application's UART code
 * (port/avr/main.c) and the bootloader: both must drive the same pin with the same polarity
 * (hardware/board.yaml -> board.h). AVR only; include after <avr/io.h> and "board.h".
 */
#ifndef RD_RS485_DE_H
#define RD_RS485_DE_H

#include <stdint.h>

static inline void de_on(void) {
#if RD_PIN_RS485_DE_ACTIVE_HIGH
    RD_PIN_RS485_DE_PORT |= _BV(RD_PIN_RS485_DE_BIT);
#else
    RD_PIN_RS485_DE_PORT &= (uint8_t)~_BV(RD_PIN_RS485_DE_BIT);
#endif
}

static inline void de_off(void) {
#if RD_PIN_RS485_DE_ACTIVE_HIGH
    RD_PIN_RS485_DE_PORT &= (uint8_t)~_BV(RD_PIN_RS485_DE_BIT);
#else
    RD_PIN_RS485_DE_PORT |= _BV(RD_PIN_RS485_DE_BIT);
#endif
}

static inline uint8_t de_is_on(void) {
#if RD_PIN_RS485_DE_ACTIVE_HIGH
    return RD_PIN_RS485_DE_PORT & _BV(RD_PIN_RS485_DE_BIT);
#else
    return !(RD_PIN_RS485_DE_PORT & _BV(RD_PIN_RS485_DE_BIT));
#endif
}

#endif
