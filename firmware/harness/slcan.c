/* slcan.c - SLCAN (Lawicel) adapter of the simulated CAN bus (see slcan.h). */
#include "slcan.h"

#include <string.h>

static const char HEX[] = "0123456789ABCDEF";

uint32_t rh_slcan_bitrate(char code) {
    static const uint32_t rates[] = {10000,  20000,  50000,  100000, 125000,
                                     250000, 500000, 800000, 1000000};
    return code >= '0' && code <= '8' ? rates[code - '0'] : 0;
}

void rh_slcan_init(rh_slcan *s, uint32_t bitrate) {
    memset(s, 0, sizeof *s);
    s->bitrate = bitrate;
}

static int hex_digit(char c) {
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    return -1;
}

/* n hex digits at p -> *v; 1 on success */
static int hex_value(const char *p, int n, uint32_t *v) {
    *v = 0;
    for (int i = 0; i < n; i++) {
        int d = hex_digit(p[i]);
        if (d < 0)
            return 0;
        *v = (*v << 4) | (uint32_t)d;
    }
    return 1;
}

/* t/r/T/R command -> frame; 1 if well formed */
static int parse_frame(const char *l, size_t len, rd_can_frame *f, int *extended) {
    int idlen = (l[0] == 'T' || l[0] == 'R') ? 8 : 3;
    int remote = l[0] == 'r' || l[0] == 'R';
    uint32_t id, dlc;
    if (len < (size_t)idlen + 2u || !hex_value(l + 1, idlen, &id) ||
        !hex_value(l + 1 + idlen, 1, &dlc))
        return 0;
    if (dlc > 8 || (idlen == 3 && id > 0x7FF) || (idlen == 8 && id > 0x1FFFFFFF))
        return 0;
    size_t want = (size_t)idlen + 2u + (remote ? 0u : 2u * dlc);
    if (len != want)
        return 0;
    memset(f, 0, sizeof *f);
    f->id = (uint16_t)id;
    f->dlc = (uint8_t)dlc;
    f->rtr = (uint8_t)remote;
    for (uint32_t i = 0; !remote && i < dlc; i++) {
        uint32_t b;
        if (!hex_value(l + idlen + 2 + 2 * i, 2, &b))
            return 0;
        f->data[i] = (uint8_t)b;
    }
    *extended = idlen == 8;
    return 1;
}

static void say(const rh_slcan_io *io, const char *text) {
    io->reply(io->ctx, text, strlen(text));
}

static void command(rh_slcan *s, const rh_slcan_io *io) {
    const char *l = s->line;
    size_t len = s->len;
    s->commands++;
    if (s->overflow)
        goto refuse;
    if (len == 0) {
        say(io, "\r");
        return;
    }
    switch (l[0]) {
    case 'S':
        if (len != 2 || s->open || !rh_slcan_bitrate(l[1]))
            goto refuse;
        s->bitrate = rh_slcan_bitrate(l[1]);
        io->bitrate(io->ctx, s->bitrate);
        say(io, "\r");
        return;
    case 's':
        if (len != 5 || s->open)
            goto refuse;
        say(io, "\r");
        return;
    case 'O':
    case 'L':
        if (len != 1 || s->open)
            goto refuse;
        s->open = 1;
        s->listen_only = l[0] == 'L';
        say(io, "\r");
        return;
    case 'C':
        if (len != 1)
            goto refuse;
        s->open = 0;
        say(io, "\r");
        return;
    case 't':
    case 'r':
    case 'T':
    case 'R': {
        rd_can_frame f;
        int extended;
        if (!s->open || s->listen_only || !parse_frame(l, len, &f, &extended))
            goto refuse;
        if (!extended) /* this bus carries standard frames only: an extended one is lost */
            io->send(io->ctx, &f);
        say(io, extended ? "Z\r" : "z\r");
        return;
    }
    case 'V':
        say(io, "V1013\r");
        return;
    case 'v':
        say(io, "v1013\r");
        return;
    case 'N':
        say(io, "NRDSM\r");
        return;
    case 'F':
        say(io, "F00\r");
        return;
    case 'Z':
    case 'M':
    case 'm':
    case 'X':
    case 'Q':
        say(io, "\r");
        return;
    default:
        break;
    }
refuse:
    s->refused++;
    say(io, "\a");
}

void rh_slcan_input(rh_slcan *s, const uint8_t *data, size_t n, const rh_slcan_io *io) {
    for (size_t i = 0; i < n; i++) {
        char c = (char)data[i];
        if (c == '\r') {
            command(s, io);
            s->len = 0;
            s->overflow = 0;
        } else if (c == '\n') {
            continue; /* some tools end lines with CR LF */
        } else if (s->len < sizeof s->line)
            s->line[s->len++] = c;
        else
            s->overflow = 1;
    }
}

size_t rh_slcan_format(const rd_can_frame *f, char *out) {
    size_t o = 0;
    out[o++] = f->rtr ? 'r' : 't';
    out[o++] = HEX[(f->id >> 8) & 7];
    out[o++] = HEX[(f->id >> 4) & 15];
    out[o++] = HEX[f->id & 15];
    out[o++] = HEX[f->dlc & 15];
    for (uint8_t i = 0; !f->rtr && i < f->dlc; i++) {
        out[o++] = HEX[f->data[i] >> 4];
        out[o++] = HEX[f->data[i] & 15];
    }
    out[o++] = '\r';
    return o;
}
