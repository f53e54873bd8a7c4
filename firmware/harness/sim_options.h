/* sim_options.h - the command-line options both simulators share (one command shape,
 * so host tests run against either), and the parsing helpers their own options use.
 *
 * Every option takes its value as the next argument or after '=' (--trace FILE, --trace=FILE).
 * Bad usage prints one line 'PROG: what: argument (see --help)' and exits with status 2.
 */
#ifndef RD_HARNESS_SIM_OPTIONS_H
#define RD_HARNESS_SIM_OPTIONS_H

#include <stdint.h>

#define RH_EXIT_USAGE 2

typedef struct rh_options {
    const char *trace;  /* --trace FILE */
    const char *eeprom; /* --eeprom FILE */
    double duration;    /* --duration S; < 0: not given */
    int realtime;       /* --realtime (--uart-pty implies it) */
    int uart_pty;       /* --uart-pty */
} rh_options;

/* The --help lines of the shared options. */
extern const char RH_OPTIONS_HELP[];

void rh_options_init(rh_options *o);

/* If argv[*i] is a shared option, takes it (and its value, advancing *i) and returns 1; else 0. */
int rh_options_take(rh_options *o, const char *prog, int argc, char **argv, int *i);

/* If argv[*i] is option `name` ("--name"), stores its value in *value, advances *i, returns 1. */
int rh_option_value(const char *prog, const char *name, int argc, char **argv, int *i,
                    const char **value);

/* Prints 'PROG: MSG[: ARG] (see --help)' and exits with status 2. */
void rh_usage_error(const char *prog, const char *msg, const char *arg);

/* Whole number (decimal or 0x hex), no sign: 1 on success. */
int rh_parse_u64(const char *s, uint64_t *out);

/* Finite number: 1 on success. */
int rh_parse_double(const char *s, double *out);

#endif
