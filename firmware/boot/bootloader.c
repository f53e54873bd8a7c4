/* bootloader.c - the beacon's boot-section bootloader: STK500v1 (what avrdude's `arduino`
 * programmer speaks) over the RS-485 bus, with the transceiver's DE driven around each reply.
 *
 * When it answers (everything else goes straight to a valid application):
 *   - after a watchdog reset with the application's handover block (handover.h): this beacon was
 *     asked, addressed and unlocked, to take an update; idle for RD_BOOT_IDLE_S -> back to the app;
 *   - after an external reset (a cable with DTR auto-reset): for one second, as optiboot does;
 *   - when no valid application is present (image_trailer.h): forever, so an interrupted update
 *     leaves a beacon that answers and can be flashed again.
 * It never writes the EEPROM (the configuration survives every update) nor the boot section, and
 * it erases the trailer page before the first page of a new image is written: an update cut short
 * anywhere leaves no startable image. After LEAVE_PROGMODE the watchdog resets the MCU and the
 * image is checked like at every start.
 *
 * On the shared bus it answers only what avrdude's `arduino` programmer sends: other bytes (and
 * bytes with a framing error) get no answer.
 *
 * Built without the C run-time (boot.mk): main is the first code of the boot section, all state
 * lives in registers and on the stack, the handover block at RAMSTART is left alone.
 */
#include <avr/boot.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <stdint.h>
#include <util/crc16.h>

#include "board.h"
#include "handover.h"
#include "image_trailer.h"
#include "rs485_de.h"

/* STK500v1 (Atmel AVR061) */
#define STK_OK 0x10
#define STK_FAILED 0x11
#define STK_INSYNC 0x14
#define STK_NOSYNC 0x15
#define CRC_EOP 0x20
#define PARM_SW_MAJOR 0x81
#define PARM_SW_MINOR 0x82
/* our own GET_PARAMETER numbers (the host's ringdot flash reads them) */
#define PARM_IMAGE_STATUS 0x90  /* 0 startable, else RD_BOOT_IMAGE_* */
#define PARM_HANDOVER_ADDR 0x91 /* the Modbus address handed over, 0 if none */
/* (the trailer itself - version, variant - is read with READ_PAGE at RD_BOARD_TRAILER_ADDR) */

#define RD_BOOT_VERSION_MAJOR 1
#define RD_BOOT_VERSION_MINOR 0

enum {
    RD_BOOT_IMAGE_OK,
    RD_BOOT_IMAGE_NONE,
    RD_BOOT_IMAGE_TOO_LONG,
    RD_BOOT_IMAGE_VARIANT,
    RD_BOOT_IMAGE_CRC
};

#define UBRR_VALUE                                                                                 \
    ((RD_BOARD_CLOCK_HZ + 4UL * RD_BOARD_BOOT_BAUD) / (8UL * RD_BOARD_BOOT_BAUD) - 1UL)
#define TRAILER ((uint16_t)RD_BOARD_TRAILER_ADDR)
#define PAGE_MASK ((uint16_t)(SPM_PAGESIZE - 1u))

/* watchdog prescaler bits (WDTCSR): 16 ms, 1 s, 8 s */
#define WDT_16MS 0u
#define WDT_1S (_BV(WDP2) | _BV(WDP1))
#define WDT_8S (_BV(WDP3) | _BV(WDP0))

int main(void) __attribute__((naked, section(".init9"), used));
static void serve(uint8_t handover_addr) __attribute__((noinline, noreturn));

static void watchdog(uint8_t prescaler_or_off) {
    __asm__ __volatile__("wdr");
    WDTCSR = _BV(WDCE) | _BV(WDE);
    WDTCSR = prescaler_or_off; /* WDE set: reset on expiry; 0: off */
}

/* RD_BOOT_IMAGE_OK when the trailer checks (image_trailer.h); 2.6 ms per KB at 16 MHz. */
static uint8_t image_status(void) {
    rd_image_trailer t;
    uint8_t *p = (uint8_t *)&t;
    uint16_t crc = 0xFFFFu;
    for (uint8_t i = 0; i < sizeof t; i++)
        p[i] = pgm_read_byte(TRAILER + i);
    if (t.magic != RD_TRAILER_MAGIC)
        return RD_BOOT_IMAGE_NONE;
    if (t.length > TRAILER)
        return RD_BOOT_IMAGE_TOO_LONG;
    if (t.variant != RD_BOARD_VARIANT_ID)
        return RD_BOOT_IMAGE_VARIANT;
    for (uint16_t a = 0; a < t.length; a++)
        crc = _crc16_update(crc, pgm_read_byte(a));
    for (uint8_t i = 0; i < sizeof t - 2u; i++)
        crc = _crc16_update(crc, p[i]);
    return crc == t.crc ? RD_BOOT_IMAGE_OK : RD_BOOT_IMAGE_CRC;
}

/* The first byte of a reply takes the bus (DE on); the next getch releases it once the last stop
 * bit has left. TXC is cleared with every byte: set between two bytes (UDR written late), it
 * would otherwise release DE under the last one. */
static void putch(uint8_t c) {
    de_on();
    while (!(UCSR0A & _BV(UDRE0)))
        ;
    UCSR0A = _BV(U2X0) | _BV(TXC0);
    UDR0 = c;
}

/* The next byte without a framing error: Modbus traffic at the bus's slower rate mostly arrives
 * with one and is dropped here. */
static uint8_t getch(void) {
    if (de_is_on()) {
        while (!(UCSR0A & _BV(TXC0)))
            ;
        de_off();
    }
    for (;;) {
        while (!(UCSR0A & _BV(RXC0)))
            ;
        uint8_t framing_error = UCSR0A & _BV(FE0); /* valid until UDR0 is read */
        uint8_t c = UDR0;
        if (!framing_error)
            return c;
    }
}

static void skip(uint8_t n) {
    while (n--)
        getch();
}

/* A command ends in CRC_EOP: answer INSYNC (1) or NOSYNC (0, the command is dropped). */
static uint8_t in_sync(void) {
    if (getch() != CRC_EOP) {
        putch(STK_NOSYNC);
        return 0;
    }
    putch(STK_INSYNC);
    return 1;
}

static void write_page(uint16_t addr, const uint8_t *buf) {
    boot_page_erase(addr);
    boot_spm_busy_wait();
    for (uint8_t i = 0; i < SPM_PAGESIZE; i += 2)
        boot_page_fill(addr + i, buf[i] | (uint16_t)buf[i + 1] << 8);
    boot_page_write(addr);
    boot_spm_busy_wait();
    boot_rww_enable();
}

static void erase_page(uint16_t addr) {
    boot_page_erase(addr);
    boot_spm_busy_wait();
    boot_rww_enable();
}

static uint8_t parameter(uint8_t which, uint8_t handover_addr) {
    switch (which) {
    case PARM_SW_MAJOR:
        return RD_BOOT_VERSION_MAJOR;
    case PARM_SW_MINOR:
        return RD_BOOT_VERSION_MINOR;
    case PARM_IMAGE_STATUS:
        return image_status();
    case PARM_HANDOVER_ADDR:
        return handover_addr;
    default:
        return 0x03;
    }
}

/* Fuse and lock reads of the UNIVERSAL command: avrdude sends the ISP instructions 50 00 (low),
 * 58 00 (lock), 50 08 (extended), 58 08 (high); bit 3 of each byte gives the Z pointer of the
 * fuse read (datasheet: reading fuse and lock bits from software). Anything else (chip erase:
 * pages are erased as they are written) answers 0. */
static uint8_t universal(uint8_t a, uint8_t b) {
    if ((a & 0xF7u) != 0x50u)
        return 0x00;
    return boot_lock_fuse_bits_get((uint16_t)(((a >> 3) & 1u) | ((b >> 2) & 2u)));
}

/* Naked: no frame before __zero_reg__ is cleared (registers are undefined at power-on); the reset
 * left SP at RAMEND. */
int main(void) {
    __asm__ __volatile__("clr __zero_reg__");
    uint8_t cause = MCUSR;
    MCUSR = 0;
    watchdog(0);    /* off (a watchdog reset leaves it on at 16 ms) */
    GPIOR0 = cause; /* the reset cause for the application (port/avr/early_init.S) */

    volatile rd_boot_handover *h = RD_BOOT_HANDOVER;
    uint8_t handover_addr = 0;
    if ((cause & _BV(WDRF)) && h->magic == RD_BOOT_HANDOVER_MAGIC &&
        (uint8_t)(h->address ^ h->address_inv) == 0xFFu)
        handover_addr = h->address;
    h->magic = 0;

    if (image_status() == RD_BOOT_IMAGE_OK) {
        if (handover_addr)
            watchdog(_BV(WDE) | WDT_8S); /* idle this long -> reset -> the application */
        else if (cause & _BV(EXTRF))
            watchdog(_BV(WDE) | WDT_1S);
        else
            ((void (*)(void))0)(); /* start the application */
    }
    serve(handover_addr);
}

/* The STK500v1 command loop. */
static void serve(uint8_t handover_addr) {

    RD_PIN_RS485_DE_DDR |= _BV(RD_PIN_RS485_DE_BIT);
    de_off();
    UCSR0A = _BV(U2X0);
    UBRR0L = (uint8_t)UBRR_VALUE;
    UCSR0B = _BV(RXEN0) | _BV(TXEN0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */

    uint16_t address = 0; /* byte address of LOAD_ADDRESS */
    uint8_t trailer_erased = 0;
    uint8_t buf[SPM_PAGESIZE];
    for (;;) {
        uint8_t cmd = getch(), result = STK_OK, value = 0, n = 0, memtype = 0;
        switch (cmd) {
        case 'A': /* GET_PARAMETER */
            value = getch();
            if (!in_sync())
                continue;
            putch(parameter(value, handover_addr));
            break;
        case 'B': /* SET_DEVICE: the part is fixed */
            skip(20);
            if (!in_sync())
                continue;
            break;
        case 'E': /* SET_DEVICE_EXT: a count byte, then count - 1 parameters */
            skip((uint8_t)(getch() - 1u));
            if (!in_sync())
                continue;
            break;
        case 'U': /* LOAD_ADDRESS, a word address */
            address = getch();
            address = (uint16_t)((address | (uint16_t)getch() << 8) << 1);
            if (!in_sync())
                continue;
            break;
        case 'V': /* UNIVERSAL */
            value = getch();
            n = getch();
            skip(2);
            if (!in_sync())
                continue;
            putch(universal(value, n));
            break;
        case 'd': /* PROG_PAGE: size (big-endian), memory type, data */
            getch();
            n = getch();
            memtype = getch();
            for (uint8_t i = 0; i < SPM_PAGESIZE; i++)
                buf[i] = i < n ? getch() : 0xFF;
            if (n > SPM_PAGESIZE) /* more than a page: take the rest, refuse it */
                skip((uint8_t)(n - SPM_PAGESIZE));
            if (!in_sync())
                continue;
            if (memtype != 'F' || (address & PAGE_MASK) || n > SPM_PAGESIZE ||
                address >= (uint16_t)RD_BOARD_BOOT_START) {
                result = STK_FAILED; /* EEPROM, the boot section or a misaligned page */
                break;
            }
            if (!trailer_erased) { /* a new image: the old one is no longer startable */
                erase_page(TRAILER & (uint16_t)~PAGE_MASK);
                trailer_erased = 1;
            }
            write_page(address, buf);
            break;
        case 't': /* READ_PAGE */
            n = getch();
            n = getch();
            memtype = getch();
            if (!in_sync())
                continue;
            if (memtype != 'F') {
                result = STK_FAILED;
                break;
            }
            while (n--)
                putch(pgm_read_byte(address++));
            break;
        case 'u': /* READ_SIGN */
            if (!in_sync())
                continue;
            putch(SIGNATURE_0);
            putch(SIGNATURE_1);
            putch(SIGNATURE_2);
            break;
        case 'Q': /* LEAVE_PROGMODE: answer, then the watchdog restarts us to check the image */
            if (!in_sync())
                continue;
            putch(STK_OK);
            while (!(UCSR0A & _BV(TXC0)))
                ;
            de_off();
            /* off first, so the 16 ms count from now (simavr keeps a running timeout through a
             * prescaler change) */
            watchdog(0);
            watchdog(_BV(WDE) | WDT_16MS);
            for (;;)
                ;
        case '0': /* GET_SYNC */
        case 'P': /* ENTER_PROGMODE */
        case 'R': /* CHIP_ERASE: pages are erased as they are written */
            if (!in_sync())
                continue;
            break;
        default: /* not a command avrdude sends (bus noise): no answer, no bus traffic */
            continue;
        }
        putch(result);
        __asm__ __volatile__("wdr"); /* a whole command: not idle */
    }
}
