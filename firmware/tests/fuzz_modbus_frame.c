/* fuzz_modbus_frame.c - libFuzzer target: arbitrary bytes and timing into the commissioning
 * server (rd_comm: assembler, handler, registers, commands, config store). Input layout:
 *   byte 0      baud index (9600 .. 115200), byte 1: bit0 start unlocked
 *   then chunks [len-1][flags][len bytes]: flags bit0 append a correct CRC, bit1 put a > t1.5
 *   silence before the last byte, bit2 no poll before the next chunk, bits 4-7 extra silence.
 * Checked on every response: length 5..256, correct CRC, our address, never to a broadcast. */
#include "modbus_test.h"

static const uint16_t bauds[] = {96, 192, 384, 576, 1152};

/* The newest response, if one was sent since `from`: well formed and from our own address (so
 * never an answer to a broadcast or to another server). */
static void check_response(const mt_bench *b, uint16_t from) {
    if (b->p.tx_frames == from)
        return;
    if (b->p.tx_frames != from + 1u)
        abort(); /* at most one response per request */
    uint16_t n = b->p.last_len;
    const uint8_t *f = b->p.tx + b->p.tx_len - n;
    if (n < 5 || n > RD_MB_MAX_ADU || rd_crc16(f, n) != 0 || f[0] != b->c.mb.address)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 2)
        return 0;
    static mt_bench b;
    mt_port_init(&b.p);
    rd_config_defaults(&b.live);
    b.now = 12345u * data[1];
    rd_comm_init(&b.c, &b.p.port, &b.live);
    rd_mb_handler h = b.c.mb.h;
    rd_mb_init(&b.c.mb, b.live.modbus_address, bauds[data[0] % 5u] * 100ul, &h);
    if (data[1] & 1u) {
        b.c.regs.unlocked = 1;
        b.c.regs.unlock_until_s = 1000;
    }
    size_t i = 2;
    uint8_t frame[RD_MB_MAX_ADU + 64];
    while (i + 2 <= size) {
        uint16_t len = (uint16_t)(data[i] + 1u);
        uint8_t flags = data[i + 1];
        i += 2;
        uint16_t n = 0;
        while (n < len && i < size && n < sizeof frame - 2)
            frame[n++] = data[i++];
        if ((flags & 1u) && n >= 2)
            n = mt_crc(frame, n);
        for (uint16_t k = 0; k < n; k++) {
            uint16_t before = b.p.tx_frames;
            b.now += b.c.mb.t_char;
            if ((flags & 2u) && k + 1u == n)
                b.now += b.c.mb.t15 + 1u;
            rd_comm_rx(&b.c, frame[k], b.now);
            check_response(&b, before);
        }
        b.now += (uint32_t)(flags >> 4) * 500u;
        if (!(flags & 4u)) {
            uint16_t before = b.p.tx_frames;
            b.now += b.c.mb.t_char + b.c.mb.t35; /* the idle end of frame (SPEC §8.1) */
            (void)rd_comm_poll(&b.c, b.now);
            check_response(&b, before);
        }
        if (b.p.tx_len > sizeof b.p.tx - 300u)
            b.p.tx_len = 0;
    }
    /* the server still answers a valid request afterwards */
    b.now += 100000;
    (void)rd_comm_poll(&b.c, b.now);
    uint8_t rs[8] = {b.c.mb.address, 8, 0, 1, 0, 0}; /* leave listen-only mode */
    (void)mt_req(&b, rs, 6);
    uint16_t before = b.p.tx_frames;
    uint8_t rd[8] = {b.c.mb.address, 3, 0, 0, 0, 1};
    (void)mt_req(&b, rd, 6);
    if (b.p.tx_frames != before + 1u)
        abort();
    if (!rd_config_fields_ok(&b.c.regs.staged) || !rd_config_fields_ok(&b.live))
        abort();
    return 0;
}
