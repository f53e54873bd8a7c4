/* regs.h - the beacon's register table behind the Modbus server (SPEC.md §7, §8.5).
 *
 * Holding registers 0..RD_CONFIG_WORDS-1 are the staged configuration; writes are range checked
 * (out of range: exception 03, nothing staged) and need the unlock (else exception 01). The staged
 * values belong to the unlock session: every unlock, lock and lapse puts staged back to live, so a
 * save can only store values written since the unlock it follows. The control block holds
 * `unlock`, `command` and `identify_seconds`; input registers report status and counters.
 * Commands: apply (program check, staged -> live), save (program check, EEPROM), revert (saved ->
 * live), factory_reset(_all), reboot, identify. Results reach the application as RD_EV_* bits.
 *
 * Credentials and lockout: credentials.h. Saves are rate-limited (a bucket of RD_SAVE_BURST, one
 * more every RD_SAVE_REFILL_S); a save that changes nothing writes nothing. Identify lasts at most
 * 60 s and, unless unlocked, starts at most once per RD_IDENTIFY_INTERVAL_S.
 */
#ifndef RD_REGS_H
#define RD_REGS_H

#include <stdint.h>

#include "config_store.h"
#include "credentials.h"
#include "modbus_rtu.h"
#include "nv_counter.h"
#include "port.h"
#include "registers.h"

#define RD_SAVE_BURST 8u
#define RD_SAVE_REFILL_S 30u
#define RD_IDENTIFY_INTERVAL_S 600u

/* Event bits (returned by rd_comm_poll) */
enum { RD_EV_APPLY = 1, RD_EV_IDENTIFY = 2, RD_EV_REBOOT = 4, RD_EV_BOOTLOADER = 8 };

typedef struct rd_regs {
    rd_config staged;        /* what holding 0.. read and write */
    rd_config *live;         /* what the application transmits */
    const rd_port *port;     /* set_osccal */
    rd_store *store;         /* save / factory_reset / the beacon key */
    rd_mb *mb;               /* counters, listen-only flag, address (set by serial) */
    rd_cred cred;            /* serial, nonce, lockout */
    rd_nv wear;              /* saves that wrote EEPROM, persisted */
    uint32_t uptime_s;       /* seconds since boot, advanced by rd_regs_tick() */
    uint32_t unlock_until_s; /* uptime at which the unlock lapses */
    uint32_t identify_until_s;
    uint32_t identify_next_s; /* a locked identify is refused before this uptime */
    uint32_t refill_s;        /* uptime of the next save token */
    uint16_t identify_seconds;
    uint16_t last_error; /* RD_ERR_*, or RD_ERR_PROGRAM + program check code */
    uint16_t apply_count, save_count, reject_count;
    uint16_t app_status;
    uint8_t save_tokens;
    uint8_t unlocked;
    uint8_t unsaved;     /* live differs from the newest saved config */
    uint8_t from_eeprom; /* live config came from EEPROM at boot */
    uint8_t events;      /* RD_EV_* collected since the last rd_regs_take_events() */
} rd_regs;

/* Start with staged = *live. `from_eeprom`: the boot config was loaded from EEPROM. */
void rd_regs_init(rd_regs *r, rd_config *live, const rd_port *port, rd_store *store, rd_mb *mb,
                  uint8_t from_eeprom);

/* Advance the clock to `uptime_s`; lapses the unlock and the identify time, refills saves. */
void rd_regs_tick(rd_regs *r, uint32_t uptime_s);

/* rd_mb_handler callbacks (ctx = rd_regs *). Return 0 or an exception code. */
uint8_t rd_regs_read(void *ctx, uint8_t table, uint16_t addr, uint16_t n, uint8_t *out);
uint8_t rd_regs_write(void *ctx, uint16_t addr, uint16_t n, const uint8_t *data);

/* Events since the last call, then cleared. */
uint8_t rd_regs_take_events(rd_regs *r);

/* For serial_ops.c: start an unlock session (staged := live) or end it (the same, locked); reject
 * with last_error `err`
 * (returns `exception`); store cfg with key (NULL: the current one), rate-limited; returns 0 or
 * an exception code. */
void rd_regs_start_session(rd_regs *r);
void rd_regs_end_session(rd_regs *r);
uint8_t rd_regs_reject(rd_regs *r, uint16_t err, uint8_t exception);
uint8_t rd_regs_persist(rd_regs *r, const rd_config *cfg, const rd_store_key *key);

#endif
