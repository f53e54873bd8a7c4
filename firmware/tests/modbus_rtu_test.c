/* modbus_rtu_test.c - Modbus RTU server conformance on the host build: framing and timing, CRC,
 * exceptions and their order, broadcast, diagnostics, identification, random frames. */
#include "modbus_test.h"
#include "encoder.h"

static void test_crc(void) {
    const uint8_t check[] = "123456789";
    MT_EQ(rd_crc16(check, 9), 0x4B37);
    /* the classic example frame 01 03 00 00 00 0A has CRC bytes C5 CD on the wire */
    uint8_t f[8] = {1, 3, 0, 0, 0, 10};
    MT_EQ(mt_crc(f, 6), 8);
    MT_EQ(f[6], 0xC5);
    MT_EQ(f[7], 0xCD);
    MT_EQ(rd_crc16(f, 8), 0); /* over a whole frame the CRC is 0 */
}

static void test_timing_constants(void) {
    rd_mb m;
    rd_mb_handler h = {0, 0, 0, 0};
    rd_mb_init(&m, 1, 19200, &h);
    MT_EQ(m.t_char, 573); /* 11 bits / 19200 Bd = 572.9 us */
    MT_EQ(m.t15, 859);
    MT_EQ(m.t35, 2005);
    rd_mb_init(&m, 1, 9600, &h);
    MT_EQ(m.t15, 1719);
    MT_EQ(m.t35, 4010);
    rd_mb_init(&m, 1, 38400, &h);
    MT_EQ(m.t15, 750);
    MT_EQ(m.t35, 1750);
    rd_mb_init(&m, 1, 115200, &h);
    MT_EQ(m.t15, 750);
    MT_EQ(m.t35, 1750);
    MT_EQ(m.t_char, 95);
}

static void test_read_holding_exact_bytes(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[8] = {1, 3, 0, 0, 0, 2}; /* beacon_id, id_bits */
    MT_EQ(mt_req(&b, f, 6), 9);
    const uint8_t exp[] = {1, 3, 4, 0, RD_HR_BEACON_ID_DEFAULT, 0, RD_HR_ID_BITS_DEFAULT};
    MT_CHECK(mt_response_is(&b, exp, sizeof exp));
    /* symbol_period, 3 words high first */
    uint8_t g[8] = {1, 3, 0, RD_HR_SYMBOL_PERIOD, 0, 3};
    MT_EQ(mt_req(&b, g, 6), 11);
    uint64_t p = ((uint64_t)mt_be16(&b.p.tx[3]) << 32) | ((uint32_t)mt_be16(&b.p.tx[5]) << 16) |
                 mt_be16(&b.p.tx[7]);
    MT_EQ(p, RD_HR_SYMBOL_PERIOD_DEFAULT);
    /* input registers */
    MT_EQ(mt_read(&b, 1, 4, RD_IR_FW_VERSION), RD_FW_VERSION);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_CONFIG_LAYOUT_VERSION), RD_CONFIG_LAYOUT_VERSION);
    /* another address: silence */
    MT_EQ(mt_read(&b, 2, 3, 0), -1000);
}

static void test_end_of_frame_needs_t35(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[8] = {1, 3, 0, 0, 0, 1};
    mt_crc(f, 6);
    for (int i = 0; i < 8; i++) {
        b.now += b.c.mb.t_char;
        rd_comm_rx(&b.c, f[i], b.now);
    }
    uint32_t t_last = b.now;
    /* idle: t3.5 of silence is proven only one character after t3.5 (a byte may be arriving) */
    b.events |= rd_comm_poll(&b.c, t_last + b.c.mb.t_char + b.c.mb.t35 - 1);
    MT_EQ(b.p.tx_frames, 0);
    b.events |= rd_comm_poll(&b.c, t_last + b.c.mb.t_char + b.c.mb.t35);
    MT_EQ(b.p.tx_frames, 1);
    /* a late poll: the next frame's first byte ends the previous frame, both answered */
    b.now = t_last + 10000;
    b.p.tx_frames = 0;
    for (int k = 0; k < 2; k++) {
        for (int i = 0; i < 8; i++) {
            b.now += b.c.mb.t_char;
            rd_comm_rx(&b.c, f[i], b.now);
        }
        b.now += b.c.mb.t35 + 10;
    }
    MT_EQ(b.p.tx_frames, 1); /* the first one, answered when the second started */
    b.events |= rd_comm_poll(&b.c, b.now + b.c.mb.t_char);
    MT_EQ(b.p.tx_frames, 2);
}

/* One end-of-frame rule (SPEC §8.1): a silence shorter than t3.5 between two bytes never ends the
 * frame, whether the next byte or a poll comes first. Each silence from t1.5 to t3.5 at 19200 Bd
 * (polled every 100 us) gives one frame discarded for its gap, never two bad-CRC frames. */
static void test_one_end_of_frame_rule(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[8] = {1, 3, 0, 0, 0, 1};
    mt_crc(f, 6);
    uint16_t gaps = 0;
    for (uint32_t s = b.c.mb.t15 + 10; s < b.c.mb.t35; s += 50) {
        for (int i = 0; i < 8; i++) {
            b.now += b.c.mb.t_char + (i == 4 ? s : 0);
            if (i == 4) /* polls during the silence and during the byte that follows it */
                for (uint32_t t = b.now - s - b.c.mb.t_char; t + 100 < b.now; t += 100)
                    b.events |= rd_comm_poll(&b.c, t);
            rd_comm_rx(&b.c, f[i], b.now);
        }
        for (int k = 0; k < 50; k++)
            mt_poll(&b, 100);
        gaps++;
    }
    MT_CHECK(gaps > 10);
    MT_EQ(b.c.mb.cnt.frame_gap, gaps);
    MT_EQ(b.c.mb.cnt.bus_comm_error, 0);
    MT_EQ(b.p.tx_frames, 0);
}

static void test_bad_crc_and_short_frames(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[8] = {1, 3, 0, 0, 0, 1};
    mt_crc(f, 6);
    f[7] ^= 1;
    MT_EQ(mt_xfer(&b, f, 8), 0);
    MT_EQ(b.c.mb.cnt.bus_comm_error, 1);
    MT_EQ(mt_xfer(&b, f, 3), 0);
    MT_EQ(b.c.mb.cnt.bus_comm_error, 2);
    MT_EQ(b.c.mb.cnt.bus_message, 0);
    MT_EQ(mt_read(&b, 1, 3, 0), RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(b.c.mb.cnt.bus_message, 1);
}

static void test_intra_frame_gap(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[8] = {1, 3, 0, 0, 0, 1};
    mt_crc(f, 6);
    /* silence of t1.5 + 100 us between bytes 4 and 5: discarded */
    for (int gap_extra = 100; gap_extra >= -100; gap_extra -= 200) {
        uint16_t frames = b.p.tx_frames;
        for (int i = 0; i < 8; i++) {
            b.now += b.c.mb.t_char;
            if (i == 4)
                b.now += (uint32_t)((int)b.c.mb.t15 + gap_extra);
            rd_comm_rx(&b.c, f[i], b.now);
        }
        for (int k = 0; k < 50; k++)
            mt_poll(&b, 100);
        if (gap_extra > 0) {
            MT_EQ(b.p.tx_frames, frames);
            MT_EQ(b.c.mb.cnt.frame_gap, 1);
        } else {
            MT_EQ(b.p.tx_frames, frames + 1); /* a silence just under t1.5 is fine */
        }
    }
    MT_EQ(mt_read(&b, 1, 3, 0), RD_HR_BEACON_ID_DEFAULT);
}

static void test_overlong_frame(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[300];
    memset(f, 0x11, sizeof f);
    f[0] = 1;
    f[1] = 8;
    mt_crc(f, 298); /* 300 bytes with a correct CRC: still too long */
    MT_EQ(mt_xfer(&b, f, 300), 0);
    MT_EQ(b.c.mb.cnt.bus_char_overrun, 1);
    MT_EQ(mt_read(&b, 1, 3, 0), RD_HR_BEACON_ID_DEFAULT);
    /* 256 bytes is the limit: an FC 08 echo of 252 data bytes is answered in full */
    f[2] = 0;
    f[3] = 0;
    MT_EQ(mt_req(&b, f, 254), 256);
    MT_CHECK(memcmp(b.p.tx, f, 256) == 0);
}

static void test_exceptions_exact_bytes(void) {
    mt_bench b;
    mt_bench_init(&b);
    /* unknown function code -> 01 */
    uint8_t f[16] = {1, 0x42, 0, 0, 0, 1};
    mt_req(&b, f, 6);
    const uint8_t e01[] = {1, 0xC2, 1};
    MT_CHECK(mt_response_is(&b, e01, 3));
    /* an exception answer (function code >= 0x80: another server's) is never answered */
    uint8_t ex[8] = {1, 0xC2, 1};
    MT_EQ(mt_req(&b, ex, 3), 0);
    /* outside the map, or partly outside -> 02 */
    uint8_t g[8] = {1, 3, 0, RD_CONFIG_WORDS, 0, 1};
    mt_req(&b, g, 6);
    const uint8_t e02[] = {1, 0x83, 2};
    MT_CHECK(mt_response_is(&b, e02, 3));
    uint8_t g2[8] = {1, 3, 0, RD_CONFIG_WORDS - 1, 0, 2};
    mt_req(&b, g2, 6);
    MT_CHECK(mt_response_is(&b, e02, 3));
    uint8_t g3[8] = {1, 4, 0, 11, 0, 1}; /* hole in the input map */
    mt_req(&b, g3, 6);
    const uint8_t e02i[] = {1, 0x84, 2};
    MT_CHECK(mt_response_is(&b, e02i, 3));
    uint8_t g4[8] = {1, 4, 0, RD_IR_END - 1, 0, 2};
    mt_req(&b, g4, 6);
    MT_CHECK(mt_response_is(&b, e02i, 3));
    /* quantity 0 / 126 -> 03, also where the address is bad (quantity first) */
    const uint8_t e03[] = {1, 0x83, 3};
    uint8_t q0[8] = {1, 3, 0xFF, 0xFF, 0, 0};
    mt_req(&b, q0, 6);
    MT_CHECK(mt_response_is(&b, e03, 3));
    uint8_t q126[8] = {1, 3, 0, 0, 0, 126};
    mt_req(&b, q126, 6);
    MT_CHECK(mt_response_is(&b, e03, 3));
    uint8_t q125[8] = {1, 3, 0, 0, 0, 125}; /* legal quantity, but beyond the map -> 02 */
    mt_req(&b, q125, 6);
    MT_CHECK(mt_response_is(&b, e02, 3));
    /* read length inconsistent -> 03 */
    uint8_t l5[8] = {1, 3, 0, 0, 0};
    mt_req(&b, l5, 5);
    MT_CHECK(mt_response_is(&b, e03, 3));
    /* FC 16: quantity 124 -> 03 (a full 124-register frame would exceed 256 bytes, so the
     * request carries fewer data bytes); byte count mismatch -> 03 */
    uint8_t q124[16] = {1, 16, 0, 0, 0, 124, 248, 0, 1, 0, 2};
    mt_req(&b, q124, 11);
    const uint8_t e16_03[] = {1, 0x90, 3};
    MT_CHECK(mt_response_is(&b, e16_03, 3));
    uint16_t w[123] = {0}; /* 123 is legal in quantity, refused for the address range */
    MT_EQ(mt_write_many(&b, 1, 0, w, 123), -2);
    uint8_t bc[16] = {1, 16, 0, 0, 0, 1, 4, 0, 5, 0, 6};
    mt_req(&b, bc, 11);
    MT_CHECK(mt_response_is(&b, e16_03, 3));
    uint8_t bc2[16] = {1, 16, 0, 0, 0, 2, 4, 0, 5};
    mt_req(&b, bc2, 9); /* says 4 bytes, carries 2 */
    MT_CHECK(mt_response_is(&b, e16_03, 3));
    /* FC 16 quantity 0 -> 03 */
    uint8_t bc3[16] = {1, 16, 0, 0, 0, 0, 0};
    mt_req(&b, bc3, 7);
    MT_CHECK(mt_response_is(&b, e16_03, 3));
    /* write to an input-only / unmapped address -> 02 */
    MT_EQ(mt_write(&b, 1, 0x0020, 1), -2);
    const uint8_t e06_02[] = {1, 0x86, 2};
    MT_CHECK(mt_response_is(&b, e06_02, 3));
    MT_EQ(b.c.mb.cnt.bus_exception, 15);
}

static void test_lock_and_staging(void) {
    mt_bench b;
    mt_bench_init(&b);
    /* locked: 01, nothing changes */
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 77), -1);
    const uint8_t e01[] = {1, 0x86, 1};
    MT_CHECK(mt_response_is(&b, e01, 3));
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_LOCKED);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 0);
    /* wrong key -> 03, still locked */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, 0x1234), -3);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_BAD_KEY);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 77), -1);
    /* unlock */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 1);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 77), 0);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), 77);
    MT_EQ(b.live.beacon_id, RD_HR_BEACON_ID_DEFAULT); /* staged only */
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_STAGED_DIRTY);
    /* out of range -> 03 and nothing staged, even for the good values of the same FC 16 */
    uint16_t w[3] = {55, 17, RD_CODING_TUPSOOK}; /* id_bits 17 is out of range */
    MT_EQ(mt_write_many(&b, 1, RD_HR_BEACON_ID, w, 3), -3);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), 77);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_CODING), RD_HR_CODING_DEFAULT);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_RANGE);
    MT_EQ(mt_write(&b, 1, RD_HR_BAUD, 193), -3);
    MT_EQ(mt_write(&b, 1, RD_HR_OSCCAL, 256), -3);
    MT_EQ(mt_write(&b, 1, RD_HR_OSCCAL, 0xFFFF), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_MODBUS_ADDRESS, 0), -3);
    MT_EQ(mt_write(&b, 1, RD_HR_MODBUS_ADDRESS, 248), -3);
    /* a multi-register value must be written whole */
    MT_EQ(mt_write(&b, 1, RD_HR_SYMBOL_PERIOD + 1, 0), -2);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_PARTIAL_WRITE);
    uint16_t two[2] = {0, 1};
    MT_EQ(mt_write_many(&b, 1, RD_HR_SYMBOL_PERIOD, two, 2), -2);
    uint16_t sp_small[3] = {0, 0x00FF, 0xFFFF}; /* below 256 ticks */
    MT_EQ(mt_write_many(&b, 1, RD_HR_SYMBOL_PERIOD, sp_small, 3), -3);
    uint16_t sp[3] = {0, 0x5800, 0x0001};
    MT_EQ(mt_write_many(&b, 1, RD_HR_SYMBOL_PERIOD, sp, 3), 0);
    MT_EQ(b.c.regs.staged.symbol_period, 0x58000001ull);
    /* the unlock lapses 60 s after the last accepted commissioning write */
    for (unsigned s = 0; s < RD_UNLOCK_TIMEOUT_S - 1; s++)
        mt_poll(&b, 1000000);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 1);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 78), 0); /* restarts the 60 s */
    for (unsigned s = 0; s < RD_UNLOCK_TIMEOUT_S - 1; s++)
        mt_poll(&b, 1000000);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 1);
    mt_poll(&b, 1000000);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 0);
    /* the lapse ended the session: what it staged is gone, staged reads live again */
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_STAGED_DIRTY, 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 79), -1);
    /* writing 0 locks and drops the staged values too */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 80), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, 0), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 79), -1);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    /* a new unlock starts a new session: values staged in the old one are not carried over */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 81), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0);
    mt_boot(&b);
    MT_EQ(b.live.beacon_id, RD_HR_BEACON_ID_DEFAULT);
}

static void test_commands(void) {
    mt_bench b;
    mt_bench_init(&b);
    /* commands other than identify need the unlock */
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_APPLY), -1);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), -1);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, 0), -3);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, 200), -3);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_BAD_COMMAND);
    /* identify: no unlock */
    MT_EQ(mt_write(&b, 1, RD_HR_IDENTIFY_SECONDS, 7), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_IDENTIFY_SECONDS, 0), -3);
    b.events = 0;
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_IDENTIFY), 0);
    MT_CHECK(b.events & RD_EV_IDENTIFY);
    MT_EQ(rd_comm_identify_seconds(&b.c), 7);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_IDENTIFY_REMAINING), 7);
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_IDENTIFY);
    /* apply with an ID that does not fit the bits: 03, live unchanged, last_error = 256 + code */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    uint16_t bad[2] = {600, 9};
    MT_EQ(mt_write_many(&b, 1, RD_HR_BEACON_ID, bad, 2), 0);
    b.events = 0;
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_APPLY), -3);
    MT_EQ(b.events & RD_EV_APPLY, 0);
    MT_EQ(b.live.beacon_id, RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_PROGRAM + RD_PERR_ID);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), -3); /* save checks too */
    MT_EQ(b.p.writes, 0);
    /* unlock + ID + coding + apply */
    uint16_t good[3] = {300, 9, RD_CODING_TUPSOOK};
    MT_EQ(mt_write_many(&b, 1, RD_HR_BEACON_ID, good, 3), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_OSCCAL, 0x80), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_APPLY), 0);
    MT_CHECK(b.events & RD_EV_APPLY);
    MT_EQ(b.live.beacon_id, 300);
    MT_EQ(b.live.coding, RD_CODING_TUPSOOK);
    MT_EQ(b.p.osccal, 0x80);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_STAGED_DIRTY, 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_APPLY_COUNT), 1);
    MT_EQ(b.p.writes, 0); /* EEPROM only on save */
    /* address change staged, save -> EEPROM, locked again */
    MT_EQ(mt_write(&b, 1, RD_HR_MODBUS_ADDRESS, 9), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0);
    MT_CHECK(b.p.writes > 0);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_CONFIG_SEQ), 1);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_CONFIG_SLOT), RD_STORE_SLOT_A);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_SAVE_COUNT), 1);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_EEPROM_WEAR + 1), 1);
    /* still answering at 1; the save ended the session, staged reads live (address 1) */
    MT_EQ(mt_read(&b, 1, 3, RD_HR_MODBUS_ADDRESS), 1);
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_UNSAVED);
    /* reboot: answered first, then the event */
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_REBOOT), -1);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    b.events = 0;
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_REBOOT), 0);
    const uint8_t echo[] = {1, 6, 1, 1, 0, RD_CMD_REBOOT};
    MT_CHECK(mt_response_is(&b, echo, 6));
    MT_CHECK(b.events & RD_EV_REBOOT);
    /* after the reboot: saved config, new address */
    b.live.beacon_id = 0;
    mt_boot(&b);
    MT_EQ(b.live.beacon_id, 300);
    MT_EQ(b.live.coding, RD_CODING_TUPSOOK);
    MT_EQ(b.live.modbus_address, 9);
    MT_EQ(b.p.osccal, 0x80);
    MT_EQ(b.p.baud, 19200);
    MT_EQ(b.p.parity, 2);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), -1000);
    MT_EQ(mt_read(&b, 9, 3, RD_HR_BEACON_ID), 300);
    MT_CHECK(mt_read(&b, 9, 4, RD_IR_STATUS) & RD_STATUS_FROM_EEPROM);
    /* factory reset: defaults live, staged and saved, but the address, baud and parity kept */
    uint16_t unlock_reset[2] = {RD_UNLOCK_KEY, RD_CMD_FACTORY_RESET};
    b.events = 0;
    MT_EQ(mt_write_many(&b, 9, RD_HR_UNLOCK, unlock_reset, 2), 0);
    MT_CHECK(b.events & RD_EV_APPLY);
    MT_EQ(b.live.beacon_id, RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(mt_read(&b, 9, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    mt_boot(&b);
    MT_EQ(b.live.beacon_id, RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(b.live.coding, RD_HR_CODING_DEFAULT);
    MT_EQ(b.live.modbus_address, 9);
    MT_EQ(mt_read(&b, 9, 4, RD_IR_CONFIG_SEQ), 2);
    /* factory_reset_all: the address too */
    unlock_reset[1] = RD_CMD_FACTORY_RESET_ALL;
    MT_EQ(mt_write_many(&b, 9, RD_HR_UNLOCK, unlock_reset, 2), 0);
    mt_boot(&b);
    MT_EQ(b.live.modbus_address, 1);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_CONFIG_SEQ), 3);
}

/* revert: the live config goes back to the saved one (an applied, unsaved run is rolled back) */
static void test_revert(void) {
    mt_bench b;
    mt_bench_init(&b);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 5), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_APPLY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_UNSAVED, 0);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 6), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_APPLY), 0);
    MT_EQ(b.live.beacon_id, 6);
    MT_CHECK(mt_read(&b, 1, 4, RD_IR_STATUS) & RD_STATUS_UNSAVED);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, 0), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_REVERT), -1); /* needs the unlock */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    b.events = 0;
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_REVERT), 0);
    MT_CHECK(b.events & RD_EV_APPLY);
    MT_EQ(b.live.beacon_id, 5);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), 5);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_STATUS) & (RD_STATUS_UNSAVED | RD_STATUS_STAGED_DIRTY), 0);
}

/* An EEPROM that does not keep what is written: save answers 04, the old copy still loads. */
static void test_save_failure_is_exception_04(void) {
    mt_bench b;
    mt_bench_init(&b);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 5), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_BEACON_ID, 6), 0);
    b.p.dead = 1; /* writes are lost from now on */
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_SAVE), -4);
    const uint8_t e04[] = {1, 0x86, 4};
    MT_CHECK(mt_response_is(&b, e04, 3));
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_EEPROM);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_UNLOCK), 1); /* a failed save does not lock */
    MT_EQ(mt_read(&b, 1, 4, RD_IR_CONFIG_SEQ), 1);
    b.p.dead = 0;
    mt_boot(&b);
    MT_EQ(b.live.beacon_id, 5);
}

/* Broadcasts never act: not the unlock, config writes, commands, identify or factory reset. */
static void test_broadcast(void) {
    mt_bench b;
    mt_bench_init(&b);
    /* the site-wide reset of the issue: unlock + factory reset in one broadcast FC 16 */
    uint8_t attack[13] = {0x00, 0x10, 0x01, 0x00, 0x00, 0x02, 0x04, 0x52, 0x44, 0x00, 0x04};
    MT_EQ(mt_req(&b, attack, 11), 0);
    MT_EQ(b.c.regs.unlocked, 0);
    MT_EQ(b.p.writes, 0);
    MT_EQ(mt_write(&b, 0, RD_HR_UNLOCK, RD_UNLOCK_KEY), -1000);
    MT_EQ(mt_write(&b, 0, RD_HR_BEACON_ID, 123), -1000);
    MT_EQ(mt_write(&b, 0, RD_HR_IDENTIFY_SECONDS, 60), -1000);
    MT_EQ(mt_write(&b, 0, RD_HR_COMMAND, RD_CMD_IDENTIFY), -1000);
    MT_EQ(b.events & RD_EV_IDENTIFY, 0);
    /* even inside a unicast-unlocked session a broadcast does nothing */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 0, RD_HR_BEACON_ID, 123), -1000);
    MT_EQ(mt_write(&b, 0, RD_HR_COMMAND, RD_CMD_SAVE), -1000);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_IDENTIFY_SECONDS), RD_HR_IDENTIFY_SECONDS_DEFAULT);
    /* broadcast read: ignored, no reply */
    MT_EQ(mt_read(&b, 0, 3, RD_HR_BEACON_ID), -1000);
    MT_EQ(b.c.mb.cnt.bus_exception, 0);
    MT_EQ(b.c.mb.cnt.server_no_response, 8);
    MT_EQ(b.p.writes, 0);
}

/* Identify: at most 60 s; while locked at most once per RD_IDENTIFY_INTERVAL_S. */
static void test_identify_bounded(void) {
    mt_bench b;
    mt_bench_init(&b);
    MT_EQ(mt_write(&b, 1, RD_HR_IDENTIFY_SECONDS, 61), -3);
    MT_EQ(mt_write(&b, 1, RD_HR_IDENTIFY_SECONDS, 3600), -3);
    MT_EQ(mt_write(&b, 1, RD_HR_IDENTIFY_SECONDS, 60), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_IDENTIFY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_IDENTIFY), -6);
    MT_EQ(mt_read(&b, 1, 4, RD_IR_LAST_ERROR), RD_ERR_RATE_LIMITED);
    unsigned on = 0, started = 1;
    for (unsigned s = 0; s < 3600; s++) { /* an hour of trying every second */
        mt_poll(&b, 1000000);
        if (mt_read(&b, 1, 4, RD_IR_IDENTIFY_REMAINING) > 0)
            on++;
        if (mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_IDENTIFY) == 0)
            started++;
    }
    MT_EQ(started, 3600 / RD_IDENTIFY_INTERVAL_S + 1);
    MT_CHECK(on <= started * 60u);
    /* unlocked (commissioning): no rate limit */
    MT_EQ(mt_write(&b, 1, RD_HR_UNLOCK, RD_UNLOCK_KEY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_IDENTIFY), 0);
    MT_EQ(mt_write(&b, 1, RD_HR_COMMAND, RD_CMD_IDENTIFY), 0);
}

static void test_diagnostics(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[16] = {1, 8, 0, 0, 0xAB, 0xCD, 0x12};
    MT_EQ(mt_req(&b, f, 7), 9); /* echo, odd data length too */
    const uint8_t echo[] = {1, 8, 0, 0, 0xAB, 0xCD, 0x12};
    MT_CHECK(mt_response_is(&b, echo, 7));
    uint8_t bad_crc[8] = {1, 3, 0, 0, 0, 1, 0, 0};
    mt_xfer(&b, bad_crc, 8);
    /* counters: 0x0B bus message (2 so far, this one included = 3) */
    uint8_t c[8] = {1, 8, 0, 0x0B, 0, 0};
    mt_req(&b, c, 6);
    const uint8_t c0b[] = {1, 8, 0, 0x0B, 0, 2};
    MT_CHECK(mt_response_is(&b, c0b, 6));
    c[3] = 0x0C;
    mt_req(&b, c, 6);
    const uint8_t c0c[] = {1, 8, 0, 0x0C, 0, 1};
    MT_CHECK(mt_response_is(&b, c0c, 6));
    c[3] = 0x0E; /* server message: 4 requests so far, the current one is counted before */
    mt_req(&b, c, 6);
    const uint8_t c0e[] = {1, 8, 0, 0x0E, 0, 4};
    MT_CHECK(mt_response_is(&b, c0e, 6));
    /* counter request with non-zero data -> 03; unknown sub-function -> 01 */
    uint8_t nz[8] = {1, 8, 0, 0x0B, 0, 1};
    mt_req(&b, nz, 6);
    const uint8_t e03[] = {1, 0x88, 3};
    MT_CHECK(mt_response_is(&b, e03, 3));
    uint8_t us[8] = {1, 8, 0, 0x03, 0, 0};
    mt_req(&b, us, 6);
    const uint8_t e01[] = {1, 0x88, 1};
    MT_CHECK(mt_response_is(&b, e01, 3));
    /* 0x0D: the two exceptions just sent */
    c[3] = 0x0D;
    mt_req(&b, c, 6);
    const uint8_t c0d[] = {1, 8, 0, 0x0D, 0, 2};
    MT_CHECK(mt_response_is(&b, c0d, 6));
    /* clear counters */
    c[3] = 0x0A;
    mt_req(&b, c, 6);
    const uint8_t c0a[] = {1, 8, 0, 0x0A, 0, 0};
    MT_CHECK(mt_response_is(&b, c0a, 6));
    MT_EQ(b.c.mb.cnt.bus_message, 0);
    MT_EQ(b.c.mb.cnt.bus_exception, 0);
    /* listen-only: nothing answered, writes not executed; restart brings it back silently */
    c[3] = 0x04;
    MT_EQ(mt_req(&b, c, 6), 0);
    MT_EQ(mt_read(&b, 1, 3, 0), -1000);
    MT_EQ(mt_write(&b, 1, RD_HR_IDENTIFY_SECONDS, 9), -1000);
    c[3] = 0x01;
    MT_EQ(mt_req(&b, c, 6), 0); /* no response to the restart while in listen-only mode */
    MT_EQ(mt_read(&b, 1, 3, RD_HR_IDENTIFY_SECONDS), RD_HR_IDENTIFY_SECONDS_DEFAULT);
    /* restart when not listen-only: echoed */
    c[4] = 0xFF;
    mt_req(&b, c, 6);
    const uint8_t rs[] = {1, 8, 0, 1, 0xFF, 0};
    MT_CHECK(mt_response_is(&b, rs, 6));
}

static void test_identification(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[8] = {1, 0x11};
    mt_req(&b, f, 2);
    const char *txt = "ringdot beacon 0.1";
    uint8_t exp[64] = {1, 0x11, 0, RD_MB_SERVER_ID, 0xFF};
    uint16_t n = (uint16_t)strlen(txt);
    memcpy(exp + 5, txt, n);
    exp[2] = (uint8_t)(2 + n);
    MT_CHECK(mt_response_is(&b, exp, (uint16_t)(5 + n)));
    /* 43/14 basic stream */
    uint8_t d[8] = {1, 0x2B, 0x0E, 0x01, 0x00};
    mt_req(&b, d, 5);
    const uint8_t basic[] = {1,   0x2B, 0x0E, 0x01, 0x83, 0,   0,   3,   0,   7,
                             'r', 'i',  'n',  'g',  'd',  'o', 't', 1,   6,   'b',
                             'e', 'a',  'c',  'o',  'n',  2,   3,   '0', '.', '1'};
    MT_CHECK(mt_response_is(&b, basic, sizeof basic));
    /* regular stream from object 2: 2, 4, 5 */
    uint8_t r[8] = {1, 0x2B, 0x0E, 0x02, 0x02};
    mt_req(&b, r, 5);
    MT_EQ(b.p.tx[7], 3);
    MT_EQ(b.p.tx[8], 2);
    /* unknown start object in a stream: restarts at 0 (5 objects) */
    r[4] = 0x03;
    mt_req(&b, r, 5);
    MT_EQ(b.p.tx[7], 5);
    MT_EQ(b.p.tx[8], 0);
    /* individual object 4 */
    uint8_t i4[8] = {1, 0x2B, 0x0E, 0x04, 0x04};
    mt_req(&b, i4, 5);
    MT_EQ(b.p.tx[7], 1);
    MT_EQ(b.p.tx[8], 4);
    MT_CHECK(memcmp(&b.p.tx[10], "ringdot LED beacon", 18) == 0);
    /* individual unknown object -> 02; other MEI type -> 01 */
    i4[4] = 0x03;
    mt_req(&b, i4, 5);
    const uint8_t e02[] = {1, 0xAB, 2};
    MT_CHECK(mt_response_is(&b, e02, 3));
    /* read code 3 (extended) is answered at the device's level (§6.21): the regular stream */
    uint8_t x[8] = {1, 0x2B, 0x0E, 0x03, 0x00};
    mt_req(&b, x, 5);
    MT_EQ(b.p.tx[1], 0x2B);
    MT_EQ(b.p.tx[3], 0x03);
    MT_EQ(b.p.tx[4], 0x83);
    MT_EQ(b.p.tx[7], 5);
    uint8_t code5[8] = {1, 0x2B, 0x0E, 0x05, 0x00};
    mt_req(&b, code5, 5);
    const uint8_t e03[] = {1, 0xAB, 3};
    MT_CHECK(mt_response_is(&b, e03, 3));
    uint8_t can[8] = {1, 0x2B, 0x0D, 0x01, 0x00};
    mt_req(&b, can, 5);
    const uint8_t e01[] = {1, 0xAB, 1};
    MT_CHECK(mt_response_is(&b, e01, 3));
}

/* 10^4 random frames, each followed by t3.5 of silence: every one is classified exactly once,
 * nothing hangs, and a valid request afterwards is answered. */
static void test_random_frames(void) {
    mt_bench b;
    mt_bench_init(&b);
    uint8_t f[300];
    const uint32_t N = 10000;
    uint32_t sent_good = 0;
    for (uint32_t k = 0; k < N; k++) {
        uint16_t n = (uint16_t)(mt_rand() % 270u);
        if (n == 0)
            n = 1;
        for (uint16_t i = 0; i < n; i++)
            f[i] = (uint8_t)mt_rand();
        if (mt_rand() % 4u == 0)
            f[0] = (uint8_t)(mt_rand() % 3u); /* often broadcast or this server */
        int good = 0;
        if (n >= 4 && n <= 256 && mt_rand() % 2u) {
            mt_crc(f, (uint16_t)(n - 2));
            good = 1;
        } else if (n >= 4 && rd_crc16(f, n) == 0 && n <= 256) {
            good = 1;
        }
        sent_good += (uint32_t)good;
        mt_xfer(&b, f, n);
    }
    const rd_mb_counters *c = &b.c.mb.cnt;
    /* listen-only or restart requests may have cleared/blocked counting: restart, then count again
     */
    MT_CHECK(c->server_message <= c->bus_message);
    MT_CHECK(c->bus_exception <= c->server_message);
    uint8_t rs[8] = {1, 8, 0, 1, 0, 0};
    mt_req(&b, rs, 6); /* leave listen-only if a random frame put us there */
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), b.c.regs.staged.beacon_id);
    /* a second run without restarts: exact accounting */
    mt_bench_init(&b);
    uint32_t good = 0, bad = 0, over = 0;
    for (uint32_t k = 0; k < N; k++) {
        uint16_t n = (uint16_t)(1 + mt_rand() % 300u);
        for (uint16_t i = 0; i < n; i++)
            f[i] = (uint8_t)mt_rand();
        f[0] = (uint8_t)(2 + mt_rand() % 200u); /* other servers: no side effects */
        if (n >= 4 && n <= 256 && mt_rand() % 2u)
            mt_crc(f, (uint16_t)(n - 2));
        if (n > 256)
            over++;
        else if (n >= 4 && rd_crc16(f, n) == 0)
            good++;
        else
            bad++;
        mt_xfer(&b, f, n);
    }
    MT_EQ(c->bus_message, good % 65536u);
    MT_EQ(c->bus_comm_error, bad % 65536u);
    MT_EQ(c->bus_char_overrun, over % 65536u);
    MT_EQ(c->server_message, 0);
    MT_EQ(b.p.tx_frames, 0);
    MT_EQ(mt_read(&b, 1, 3, RD_HR_BEACON_ID), RD_HR_BEACON_ID_DEFAULT);
    (void)sent_good;
}

int main(void) {
    test_crc();
    test_timing_constants();
    test_read_holding_exact_bytes();
    test_end_of_frame_needs_t35();
    test_one_end_of_frame_rule();
    test_bad_crc_and_short_frames();
    test_intra_frame_gap();
    test_overlong_frame();
    test_exceptions_exact_bytes();
    test_lock_and_staging();
    test_commands();
    test_revert();
    test_identify_bounded();
    test_save_failure_is_exception_04();
    test_broadcast();
    test_diagnostics();
    test_identification();
    test_random_frames();
    MT_DONE("modbus_rtu_test");
}
