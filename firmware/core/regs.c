/* regs.c - register table, unlock sessions, staging and commands (SPEC.md §7, §8.5). */
#include "regs.h"

#include "program.h"

void rd_regs_init(rd_regs *r, rd_config *live, const rd_port *port, rd_store *store, rd_mb *mb,
                  uint8_t from_eeprom) {
    r->staged = *live;
    r->live = live;
    r->port = port;
    r->store = store;
    r->mb = mb;
    rd_cred_init(&r->cred, port, store);
    rd_nv_load(&r->wear, port, RD_CRED_NV_WEAR);
    r->uptime_s = 0;
    r->unlock_until_s = 0;
    r->identify_until_s = 0;
    r->identify_next_s = 0;
    r->refill_s = RD_SAVE_REFILL_S;
    r->identify_seconds = RD_HR_IDENTIFY_SECONDS_DEFAULT;
    r->last_error = RD_ERR_NONE;
    r->apply_count = r->save_count = r->reject_count = 0;
    r->app_status = 0;
    r->save_tokens = RD_SAVE_BURST;
    r->unlocked = 0;
    r->unsaved = 0;
    r->from_eeprom = from_eeprom;
    r->events = 0;
}

void rd_regs_end_session(rd_regs *r) {
    r->unlocked = 0;
    r->staged = *r->live;
}

void rd_regs_start_session(rd_regs *r) {
    r->staged = *r->live;
    r->unlocked = 1;
    r->unlock_until_s = r->uptime_s + RD_UNLOCK_TIMEOUT_S;
}

void rd_regs_tick(rd_regs *r, uint32_t uptime_s) {
    r->uptime_s = uptime_s;
    rd_cred_tick(&r->cred, uptime_s);
    if (r->unlocked && (int32_t)(uptime_s - r->unlock_until_s) >= 0)
        rd_regs_end_session(r);
    while ((int32_t)(uptime_s - r->refill_s) >= 0) {
        r->refill_s += RD_SAVE_REFILL_S;
        if (r->save_tokens < RD_SAVE_BURST)
            r->save_tokens++;
    }
}

uint8_t rd_regs_take_events(rd_regs *r) {
    uint8_t e = r->events;
    r->events = 0;
    return e;
}

static uint8_t configs_differ(const rd_config *a, const rd_config *b) {
    for (uint16_t i = 0; i < RD_CONFIG_WORDS; i++)
        if (rd_config_word(a, i) != rd_config_word(b, i))
            return 1;
    return 0;
}

static uint16_t remaining(uint32_t until, uint32_t now) {
    int32_t d = (int32_t)(until - now);
    return d <= 0 ? 0 : (d > 0xFFFF ? 0xFFFFu : (uint16_t)d);
}

static uint16_t status_bits(const rd_regs *r) {
    uint16_t s = 0;
    if (r->unlocked)
        s |= RD_STATUS_UNLOCKED;
    if (configs_differ(&r->staged, r->live))
        s |= RD_STATUS_STAGED_DIRTY;
    if (r->from_eeprom)
        s |= RD_STATUS_FROM_EEPROM;
    if (remaining(r->identify_until_s, r->uptime_s))
        s |= RD_STATUS_IDENTIFY;
    if (r->mb && r->mb->listen_only)
        s |= RD_STATUS_LISTEN_ONLY;
    if (r->store && r->store->key.set)
        s |= RD_STATUS_KEY_SET;
    if (r->unsaved)
        s |= RD_STATUS_UNSAVED;
    if (rd_cred_locked_out(&r->cred))
        s |= RD_STATUS_LOCKED_OUT;
    return s;
}

static uint16_t input_word(const rd_regs *r, uint16_t a) {
    const rd_mb_counters *c = r->mb ? &r->mb->cnt : 0;
    if (a >= RD_IR_SERIAL && a < RD_IR_SERIAL + RD_IR_SERIAL_COUNT) {
        const uint8_t *p = &r->cred.serial[2u * (a - RD_IR_SERIAL)];
        return (uint16_t)(((uint16_t)p[0] << 8) | p[1]);
    }
    switch (a) {
    case RD_IR_FW_VERSION:
        return RD_FW_VERSION;
    case RD_IR_CONFIG_LAYOUT_VERSION:
        return RD_CONFIG_LAYOUT_VERSION;
    case RD_IR_STATUS:
        return status_bits(r);
    case RD_IR_APP_STATUS:
        return r->app_status;
    case RD_IR_LAST_ERROR:
        return r->last_error;
    case RD_IR_CONFIG_SEQ:
        return r->store ? r->store->seq : 0;
    case RD_IR_CONFIG_SLOT:
        return r->store ? r->store->slot : 0;
    case RD_IR_UNLOCK_REMAINING:
        return r->unlocked ? remaining(r->unlock_until_s, r->uptime_s) : 0;
    case RD_IR_IDENTIFY_REMAINING:
        return remaining(r->identify_until_s, r->uptime_s);
    case RD_IR_UPTIME:
        return (uint16_t)(r->uptime_s >> 16);
    case RD_IR_UPTIME + 1u:
        return (uint16_t)r->uptime_s;
    case RD_IR_APPLY_COUNT:
        return r->apply_count;
    case RD_IR_SAVE_COUNT:
        return r->save_count;
    case RD_IR_REJECT_COUNT:
        return r->reject_count;
    case RD_IR_AUTH_ATTEMPTS:
        return r->cred.attempts;
    case RD_IR_AUTH_FAILURES:
        return rd_cred_failures(&r->cred);
    case RD_IR_LOCKOUT_REMAINING:
        return rd_cred_lockout_remaining(&r->cred);
    case RD_IR_EEPROM_WEAR:
        return (uint16_t)(r->wear.value >> 16);
    case RD_IR_EEPROM_WEAR + 1u:
        return (uint16_t)r->wear.value;
    case RD_IR_SAVE_TOKENS:
        return r->save_tokens;
    default:
        break;
    }
    if (c && a >= RD_IR_BUS_MESSAGE_COUNT && a <= RD_IR_FRAME_GAP_COUNT)
        return (&c->bus_message)[a - RD_IR_BUS_MESSAGE_COUNT];
    return 0;
}

static uint16_t holding_word(const rd_regs *r, uint16_t a) {
    if (a < RD_CONFIG_WORDS)
        return rd_config_word(&r->staged, a);
    if (a == RD_HR_UNLOCK)
        return r->unlocked;
    if (a == RD_HR_IDENTIFY_SECONDS)
        return r->identify_seconds;
    return 0; /* command: write only */
}

uint8_t rd_regs_read(void *ctx, uint8_t table, uint16_t addr, uint16_t n, uint8_t *out) {
    const rd_regs *r = (const rd_regs *)ctx;
    for (uint16_t i = 0; i < n; i++) {
        uint16_t a = (uint16_t)(addr + i);
        if (table == RD_MB_HOLDING ? rd_hr_flags(a) == 0 : !rd_ir_mapped(a))
            return RD_MB_EX_ILLEGAL_ADDRESS;
    }
    for (uint16_t i = 0; i < n; i++) {
        uint16_t a = (uint16_t)(addr + i);
        uint16_t w = table == RD_MB_HOLDING ? holding_word(r, a) : input_word(r, a);
        out[2u * i] = (uint8_t)(w >> 8);
        out[2u * i + 1u] = (uint8_t)w;
    }
    return 0;
}

uint8_t rd_regs_reject(rd_regs *r, uint16_t err, uint8_t exception) {
    r->last_error = err;
    r->reject_count++;
    return exception;
}

static void make_live(rd_regs *r, const rd_config *c) {
    *r->live = *c;
    if (c->osccal <= 0xFFu && r->port && r->port->set_osccal)
        r->port->set_osccal(r->port->ctx, (uint8_t)c->osccal);
    r->events |= RD_EV_APPLY;
}

uint8_t rd_regs_persist(rd_regs *r, const rd_config *cfg, const rd_store_key *key) {
    if (!r->store)
        return rd_regs_reject(r, RD_ERR_EEPROM, RD_MB_EX_DEVICE_FAILURE);
    if (r->save_tokens == 0)
        return rd_regs_reject(r, RD_ERR_RATE_LIMITED, RD_MB_EX_DEVICE_BUSY);
    uint8_t e = key ? rd_store_save_key(r->store, cfg, key) : rd_store_save(r->store, cfg);
    if (r->store->wrote) { /* a failed save may have written too: it wears the EEPROM alike */
        r->save_tokens--;
        rd_nv_store(&r->wear, r->port, r->wear.value + 1u);
    }
    if (e)
        return rd_regs_reject(r, RD_ERR_EEPROM, RD_MB_EX_DEVICE_FAILURE);
    r->save_count++;
    r->unsaved = configs_differ(r->live, cfg);
    return 0;
}

/* Factory defaults into *c; `keep_bus`: with this beacon's address, baud and parity. */
static void factory_config(const rd_regs *r, rd_config *c, uint8_t keep_bus) {
    rd_config_defaults(c);
    if (keep_bus) {
        c->modbus_address = r->live->modbus_address;
        c->baud = r->live->baud;
        c->parity = r->live->parity;
    }
}

/* Commands work on r->staged (no config copy on the stack: this runs deep in the Modbus
 * handler on a 2 KiB MCU); the ones that replace it end the session. Out of line: 380 bytes less
 * AVR flash, no deeper stack. */
static __attribute__((noinline)) uint8_t command(rd_regs *r, uint16_t cmd) {
    if (cmd == RD_CMD_IDENTIFY) {
        if (!r->unlocked && (int32_t)(r->uptime_s - r->identify_next_s) < 0)
            return rd_regs_reject(r, RD_ERR_RATE_LIMITED, RD_MB_EX_DEVICE_BUSY);
        r->identify_until_s = r->uptime_s + r->identify_seconds;
        r->identify_next_s = r->uptime_s + RD_IDENTIFY_INTERVAL_S;
        r->events |= RD_EV_IDENTIFY;
        return 0;
    }
    if (!r->unlocked)
        return rd_regs_reject(r, RD_ERR_LOCKED, RD_MB_EX_ILLEGAL_FUNCTION);
    if (cmd == RD_CMD_APPLY || cmd == RD_CMD_SAVE) {
        int e = rd_program_check(&r->staged);
        if (e != 0)
            return rd_regs_reject(r, (uint16_t)(RD_ERR_PROGRAM + (e & 0xFF)),
                                  RD_MB_EX_ILLEGAL_VALUE);
        if (cmd == RD_CMD_SAVE) {
            uint8_t s = rd_regs_persist(r, &r->staged, 0);
            if (s == 0)
                rd_regs_end_session(r);
            return s;
        }
        make_live(r, &r->staged);
        r->unsaved = (uint8_t)!rd_store_is_newest(r->store, r->live);
        r->apply_count++;
        return 0;
    }
    if (cmd == RD_CMD_REVERT) {
        rd_store_read_newest(r->store, &r->staged);
        make_live(r, &r->staged);
        r->unsaved = 0;
        return 0;
    }
    if (cmd == RD_CMD_FACTORY_RESET || cmd == RD_CMD_FACTORY_RESET_ALL) {
        static const rd_store_key none = {0, {0}};
        factory_config(r, &r->staged, (uint8_t)(cmd == RD_CMD_FACTORY_RESET));
        uint8_t e = rd_regs_persist(r, &r->staged, cmd == RD_CMD_FACTORY_RESET_ALL ? &none : 0);
        if (e) {
            rd_regs_end_session(r);
            return e;
        }
        make_live(r, &r->staged);
        r->unsaved = 0;
        rd_regs_end_session(r);
        return 0;
    }
    if (cmd == RD_CMD_REBOOT_TO_BOOTLOADER) { /* a firmware update over the bus (firmware/boot) */
        if (!r->port->reboot_to_bootloader)
            return rd_regs_reject(r, RD_ERR_BAD_COMMAND, RD_MB_EX_ILLEGAL_VALUE);
        r->events |= RD_EV_BOOTLOADER; /* the response goes out first */
        return 0;
    }
    r->events |= RD_EV_REBOOT; /* RD_CMD_REBOOT: the response goes out first */
    return 0;
}

static uint8_t unlock_write(rd_regs *r, uint16_t w) {
    if (w == 0) {
        rd_regs_end_session(r);
        return 0;
    }
    uint8_t c = rd_cred_check_factory(&r->cred, w);
    if (c == RD_CRED_LOCKED_OUT)
        return rd_regs_reject(r, RD_ERR_LOCKED_OUT, RD_MB_EX_DEVICE_BUSY);
    if (c != RD_CRED_OK) /* a wrong guess does not end someone's session */
        return rd_regs_reject(r, RD_ERR_BAD_KEY, RD_MB_EX_ILLEGAL_VALUE);
    rd_regs_start_session(r);
    return 0;
}

/* Start address of the first value in [addr, end) outside its range, or `end`. Out of line: its
 * 64-bit temporaries stay off the stack of the commands (the deepest Modbus path). */
static __attribute__((noinline)) uint16_t first_bad_value(uint16_t addr, uint16_t end,
                                                          const uint8_t *data) {
    for (uint16_t a = addr; a != end; a = (uint16_t)(a + rd_hr_count(a))) {
        uint64_t v = 0;
        for (uint16_t k = 0; k < rd_hr_count(a); k++) {
            const uint8_t *p = data + 2u * (a - addr + k);
            v = (v << 16) | (uint16_t)(((uint16_t)p[0] << 8) | p[1]);
        }
        if (!rd_hr_value_ok(a, v))
            return a;
    }
    return end;
}

uint8_t rd_regs_write(void *ctx, uint16_t addr, uint16_t n, const uint8_t *data) {
    rd_regs *r = (rd_regs *)ctx;
    uint16_t end = (uint16_t)(addr + n); /* callers guarantee addr + n <= 0x10000 */
    uint8_t locked_reg = 0;
    /* 02: every register mapped and writable; multi-register values covered whole */
    for (uint16_t i = 0; i < n; i++) {
        uint8_t f = rd_hr_flags((uint16_t)(addr + i));
        if (!(f & RD_REG_F_WRITE))
            return rd_regs_reject(r, RD_ERR_ADDRESS, RD_MB_EX_ILLEGAL_ADDRESS);
        if (f & RD_REG_F_UNLOCK)
            locked_reg = 1;
    }
    uint16_t last = rd_hr_start((uint16_t)(end - 1u));
    if (rd_hr_start(addr) != addr || (uint16_t)(last + rd_hr_count(last)) != end)
        return rd_regs_reject(r, RD_ERR_PARTIAL_WRITE, RD_MB_EX_ILLEGAL_ADDRESS);
    /* 01: commissioning registers need the unlock */
    if (locked_reg && !r->unlocked)
        return rd_regs_reject(r, RD_ERR_LOCKED, RD_MB_EX_ILLEGAL_FUNCTION);
    /* 03: every value in range, all checked before anything is staged */
    uint16_t bad = first_bad_value(addr, end, data);
    if (bad != end)
        return rd_regs_reject(r, bad == RD_HR_COMMAND ? RD_ERR_BAD_COMMAND : RD_ERR_RANGE,
                              RD_MB_EX_ILLEGAL_VALUE);
    if (addr < RD_CONFIG_WORDS) {
        for (uint16_t a = addr; a != end; a++) {
            const uint8_t *p = data + 2u * (a - addr);
            rd_config_set_word(&r->staged, a, (uint16_t)(((uint16_t)p[0] << 8) | p[1]));
        }
        r->unlock_until_s = r->uptime_s + RD_UNLOCK_TIMEOUT_S;
        return 0;
    }
    /* control block, in address order (so unlock + command in one FC 16 works) */
    for (uint16_t a = addr; a != end; a++) {
        const uint8_t *p = data + 2u * (a - addr);
        uint16_t w = (uint16_t)(((uint16_t)p[0] << 8) | p[1]);
        uint8_t e = 0;
        if (a == RD_HR_UNLOCK)
            e = unlock_write(r, w);
        else if (a == RD_HR_IDENTIFY_SECONDS)
            r->identify_seconds = w;
        else if (a == RD_HR_COMMAND)
            e = command(r, w);
        if (e)
            return e;
    }
    return 0;
}
