/* core_cycles_sim.c - runs core_cycles_avr.elf in simavr (libsimavr) and prints the measured CPU
 * cycles per rd_eg_next() call. Usage: core_cycles_sim ELF DONE_ADDR WORST_ADDR MEAN_ADDR (data
 * addresses from avr-nm, as `make core-cycles` passes them). */
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: %s ELF DONE_ADDR WORST_ADDR MEAN_ADDR\n", argv[0]);
        return 2;
    }
    elf_firmware_t f = {{0}};
    if (elf_read_firmware(argv[1], &f) != 0)
        return 1;
    avr_t *avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        return 1;
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &f);
    unsigned long done = strtoul(argv[2], 0, 16) & 0xFFFF, worst = strtoul(argv[3], 0, 16) & 0xFFFF,
                  mean = strtoul(argv[4], 0, 16) & 0xFFFF;
    for (long i = 0; i < 500000000L && !avr->data[done]; i++) {
        int st = avr_run(avr);
        if (st == cpu_Done || st == cpu_Crashed)
            break;
    }
    if (!avr->data[done]) {
        fprintf(stderr, "core_cycles: the AVR program did not finish\n");
        return 1;
    }
    static const char *const names[] = {"rupsook ring (symbols)",  "tupsook ring (chips)",
                                        "upsook ring (HF, chips)", "upsook dot (constant)",
                                        "lookup ring (HF, chips)", "ufsook ring (HF, chips)",
                                        "empty call (overhead)"};
    for (int k = 0; k < 7; k++)
        printf("core_cycles: %-26s mean %4u worst %4u CPU cycles per rd_eg_next()\n", names[k],
               avr->data[mean + 2 * k] | avr->data[mean + 2 * k + 1] << 8,
               avr->data[worst + 2 * k] | avr->data[worst + 2 * k + 1] << 8);
    return 0;
}
