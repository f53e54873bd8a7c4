/* early_init.S - first code after reset, before the C runtime touches RAM (section .init3).
 * Saves the reset cause (MCUSR, or the copy the bootloader left in GPIOR0 when it cleared MCUSR),
 * clears MCUSR and stops the watchdog: after a watchdog reset the watchdog stays enabled with its
 * shortest timeout (16 ms) and WDRF must be cleared before WDE can be, or the start-up would be
 * cut short by a reset loop. */
#include <avr/io.h>

    .section .init3,"ax",@progbits
    .global rd_avr_early_init
rd_avr_early_init:
    in r24, _SFR_IO_ADDR(MCUSR)
    in r25, _SFR_IO_ADDR(GPIOR0)     ; the bootloader (firmware/boot) cleared MCUSR and left it here
    or r24, r25
    out _SFR_IO_ADDR(GPIOR0), r1
    sts rd_avr_reset_cause, r24
    out _SFR_IO_ADDR(MCUSR), r1
    wdr
    ldi r24, (1 << WDCE) | (1 << WDE)
    sts WDTCSR, r24
    sts WDTCSR, r1
