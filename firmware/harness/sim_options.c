/* sim_options.c - see sim_options.h. */
#include "sim_options.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char RH_OPTIONS_HELP[] =
    "  --uart-pty             create a pty for the RS-485 bus; the first stdout line is\n"
    "                         'pty: /dev/pts/N'. The virtual clock then follows the wall clock.\n"
    "  --trace FILE           write the LED edge trace (SPEC §5: '# key=value' header, then\n"
    "                         't_ns ring dot' lines), streamed to FILE.part and renamed to FILE\n"
    "                         when the run ends (duration over, SIGTERM, SIGINT)\n"
    "  --eeprom FILE          file-backed EEPROM (1024 bytes; a missing or empty file is an\n"
    "                         erased EEPROM and is created), written byte by byte\n"
    "  --duration S           run S virtual seconds, then exit 0 (without --realtime: as fast\n"
    "                         as possible)\n"
    "  --realtime             pace the virtual clock to the wall clock (implied by --uart-pty)\n";

void rh_options_init(rh_options *o) {
    memset(o, 0, sizeof *o);
    o->duration = -1;
}

void rh_usage_error(const char *prog, const char *msg, const char *arg) {
    fprintf(stderr, "%s: %s%s%s (see --help)\n", prog, msg, arg ? ": " : "", arg ? arg : "");
    exit(RH_EXIT_USAGE);
}

int rh_parse_u64(const char *s, uint64_t *out) {
    char *end;
    errno = 0;
    if (!*s || *s == '-' || *s == '+' || *s == ' ')
        return 0;
    unsigned long long v = strtoull(s, &end, 0);
    if (errno || *end)
        return 0;
    *out = v;
    return 1;
}

int rh_parse_double(const char *s, double *out) {
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || !*s || *end || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

int rh_option_value(const char *prog, const char *name, int argc, char **argv, int *i,
                    const char **value) {
    const char *a = argv[*i];
    size_t n = strlen(name);
    if (strncmp(a, "--", 2) != 0 || strncmp(a + 2, name, n) != 0)
        return 0;
    if (a[2 + n] == '=') {
        *value = a + 3 + n;
        return 1;
    }
    if (a[2 + n] != '\0')
        return 0;
    if (*i + 1 >= argc)
        rh_usage_error(prog, "option needs a value", a);
    *value = argv[++*i];
    return 1;
}

int rh_options_take(rh_options *o, const char *prog, int argc, char **argv, int *i) {
    const char *a = argv[*i], *v;
    if (!strcmp(a, "--uart-pty")) {
        o->uart_pty = 1;
        o->realtime = 1;
    } else if (!strcmp(a, "--realtime"))
        o->realtime = 1;
    else if (rh_option_value(prog, "trace", argc, argv, i, &v))
        o->trace = v;
    else if (rh_option_value(prog, "eeprom", argc, argv, i, &v))
        o->eeprom = v;
    else if (rh_option_value(prog, "duration", argc, argv, i, &v)) {
        if (!rh_parse_double(v, &o->duration) || o->duration < 0 || o->duration > 1e6)
            rh_usage_error(prog, "--duration expects seconds, 0..1e6", v);
    } else
        return 0;
    if ((o->trace && !*o->trace) || (o->eeprom && !*o->eeprom))
        rh_usage_error(prog, "empty file name", a);
    return 1;
}
