/* avrsim_hex.c - Intel HEX loader for --bootloader. Record types 00-05 (simavr 1.6's reader stops
 * at type 03, which optiboot's hex contains). */
#include <stdlib.h>
#include <string.h>

#include "avrsim.h"

static int hexval(const char *p, int n, unsigned *out) {
    unsigned v = 0;
    for (int i = 0; i < n; i++) {
        char c = p[i];
        v <<= 4;
        if (c >= '0' && c <= '9')
            v |= (unsigned)(c - '0');
        else if (c >= 'A' && c <= 'F')
            v |= (unsigned)(c - 'A' + 10);
        else if (c >= 'a' && c <= 'f')
            v |= (unsigned)(c - 'a' + 10);
        else
            return -1;
    }
    *out = v;
    return 0;
}

static void bad_record(FILE *f, const char *path, unsigned lineno, const char *what) {
    fclose(f);
    fprintf(stderr, "%s: %s:%u: %s\n", PROG, path, lineno, what);
    exit(RH_EXIT_USAGE);
}

uint32_t hex_load_into_flash(const char *path) {
    FILE *f = fopen(path, "r");
    if (!f)
        avrsim_die("cannot read the hex file", path);
    char line[600];
    uint32_t base = 0, lowest = UINT32_MAX;
    unsigned lineno = 0;
    int eof = 0;
    while (!eof && fgets(line, sizeof line, f)) {
        lineno++;
        size_t n = strcspn(line, "\r\n");
        line[n] = 0;
        if (n == 0)
            continue;
        unsigned count, addr, type, sum = 0, v;
        if (line[0] != ':' || n < 11 || hexval(line + 1, 2, &count) || hexval(line + 3, 4, &addr) ||
            hexval(line + 7, 2, &type) || n != 11 + 2 * count)
            bad_record(f, path, lineno, "malformed Intel HEX record");
        for (size_t i = 1; i + 1 < n; i += 2) {
            if (hexval(line + i, 2, &v))
                bad_record(f, path, lineno, "malformed Intel HEX record");
            sum += v;
        }
        if ((sum & 0xFFu) != 0)
            bad_record(f, path, lineno, "Intel HEX checksum error");
        if (type == 0) {
            for (unsigned i = 0; i < count; i++) {
                uint32_t a = base + addr + i;
                hexval(line + 9 + 2 * i, 2, &v);
                if (a > avr->flashend) {
                    char msg[128];
                    snprintf(msg, sizeof msg,
                             "data at 0x%05x lies past the end of the 32 KB flash (this "
                             "bootloader does not fit the boot section)",
                             (unsigned)a);
                    bad_record(f, path, lineno, msg);
                }
                avr->flash[a] = (uint8_t)v;
                if (a < lowest)
                    lowest = a;
            }
        } else if (type == 1) {
            eof = 1;
        } else if (type == 2 || type == 4) {
            hexval(line + 9, 4, &v);
            base = type == 2 ? v << 4 : v << 16;
        }
    }
    fclose(f);
    if (lowest == UINT32_MAX)
        avrsim_die("hex file holds no data", path);
    return lowest;
}
