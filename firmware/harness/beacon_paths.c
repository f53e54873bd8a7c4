/* beacon_paths.c - see beacon_paths.h. */
#define _POSIX_C_SOURCE 200809L /* strdup */
#include "beacon_paths.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

char *rh_beacon_path(const char *path, int k, int count, int address) {
    char buf[4096];
    size_t o = 0;
    int placeholder = 0;
    for (const char *p = path; *p && o + 16 < sizeof buf;) {
        if (!strncmp(p, "{n}", 3)) {
            o += (size_t)snprintf(buf + o, sizeof buf - o, "%d", k);
            p += 3;
            placeholder = 1;
        } else if (!strncmp(p, "{address}", 9) && address >= 0) {
            o += (size_t)snprintf(buf + o, sizeof buf - o, "%d", address);
            p += 9;
            placeholder = 1;
        } else
            buf[o++] = *p++;
    }
    buf[o] = '\0';
    if (count > 1 && !placeholder && o + 16 < sizeof buf)
        snprintf(buf + o, sizeof buf - o, ".%d", k);
    char *s = strdup(buf);
    if (!s)
        exit(1);
    return s;
}
