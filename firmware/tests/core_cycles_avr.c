/* core_cycles_avr.c - ATmega328P program that times rd_eg_next() with Timer1 at clk/1 for several
 * programs and leaves the results in RAM (read by core_cycles_sim.c under simavr). Not a unit test:
 * `make -C firmware core-cycles` prints the figures. */
#include <avr/io.h>

#include "edgegen.h"
#include "program.h"

#define CALLS 2000u

volatile uint16_t res_worst[8], res_mean[8];
volatile uint8_t res_done;
static rd_program prog;
static rd_eg gen;

/* A call with the same arguments that does nothing: the measuring overhead. */
__attribute__((noinline)) uint8_t empty_call(rd_eg *g, const rd_program *p, uint8_t ch,
                                             rd_edge *e) {
    (void)g;
    (void)p;
    (void)ch;
    e->tick = 0;
    return 1;
}

static void run(uint8_t slot, const rd_config *c, uint8_t ch, uint8_t empty) {
    rd_program_build(&prog, c);
    rd_eg_start(&gen, 0);
    uint16_t worst = 0;
    uint32_t sum = 0;
    rd_edge e;
    for (uint16_t i = 0; i < CALLS; i++) {
        uint16_t t0 = TCNT1;
        if (empty)
            empty_call(&gen, &prog, ch, &e);
        else
            rd_eg_next(&gen, &prog, ch, &e);
        uint16_t dt = (uint16_t)(TCNT1 - t0);
        if (dt > worst)
            worst = dt;
        sum += dt;
    }
    res_worst[slot] = worst;
    res_mean[slot] = (uint16_t)(sum / CALLS);
}

int main(void) {
    TCCR1B = _BV(CS10);
    rd_config c;
    rd_config_defaults(&c); /* RUPSOOK 9 bits, ring/dot, 30 fps design */
    run(0, &c, RD_CH_RING, 0);
    c.coding = RD_CODING_TUPSOOK;
    c.symbol_period = ((uint64_t)16000000 << 16) / 30 + 1234;
    c.carrier_n = 4;
    run(1, &c, RD_CH_RING, 0);
    c.coding = RD_CODING_UPSOOK;
    c.led_keys = RD_KEYS_RING;
    c.beacon_id = 0x15;
    c.id_bits = 5;
    run(2, &c, RD_CH_RING, 0);
    run(3, &c, RD_CH_DOT, 0);
    c.coding = RD_CODING_LOOKUP;
    c.led_keys = RD_KEYS_BOTH;
    c.carrier_n = 25;
    c.symbol_period = ((uint64_t)16000000 << 16) * 25 / 165;
    run(4, &c, RD_CH_RING, 0);
    c.coding = RD_CODING_UFSOOK;
    c.carrier_n = 4;
    c.symbol_period = ((uint64_t)16000000 << 16) / 15 + 77;
    run(5, &c, RD_CH_RING, 0);
    run(6, &c, RD_CH_RING, 1);
    res_done = 1;
    for (;;) {
    }
}
