/* encoder.c - packet symbol strings per coding (SPEC §3). */
#include "encoder.h"

/* Copies a header and returns the write position after it. */
static char *put(char *w, const char *s) {
    while (*s)
        *w++ = *s++;
    return w;
}

/* Checks bits and ID range common to every coding that carries an ID. */
static int check_id(const rd_config *cfg) {
    if (cfg->id_bits < 1 || cfg->id_bits > 16)
        return RD_PERR_BITS;
    if ((uint32_t)cfg->beacon_id >= ((uint32_t)1 << cfg->id_bits))
        return RD_PERR_ID;
    return RD_PERR_OK;
}

/* 1 if the cyclic packet s[0..n) contains "1110" at any start other than 0 (Lookup rule, §3.5). */
static int lookup_header_repeats(const char *s, int n) {
    static const char hdr[4] = {'1', '1', '1', '0'};
    for (int p = 1; p < n; p++) {
        int j = 0;
        while (j < 4 && s[(p + j) % n] == hdr[j])
            j++;
        if (j == 4)
            return 1;
    }
    return 0;
}

int rd_encode(const rd_config *cfg, char *out) {
    char *w = out;
    int err = RD_PERR_OK;
    out[0] = '\0';
    switch (cfg->coding) {
    case RD_CODING_OFF:
        w = put(w, "O");
        break;
    case RD_CODING_STEADY:
        w = put(w, "H");
        break;
    case RD_CODING_SPB:
        w = put(w, "HL");
        break;
    case RD_CODING_RUPSOOK:
    case RD_CODING_TUPSOOK:
    case RD_CODING_UPSOOK:
    case RD_CODING_UFSOOK:
    case RD_CODING_LOOKUP:
        err = check_id(cfg);
        if (err)
            return -err;
        break;
    default:
        return -RD_PERR_CODING;
    }
    if (cfg->coding == RD_CODING_RUPSOOK) {
        if (cfg->header == RD_HEADER_LONG)
            w = put(w, "LHHHL");
        else if (cfg->header == RD_HEADER_SHORT) {
            /* HHHL is legal only when the last data symbol is L (last bit 1), §3.1. */
            if ((cfg->beacon_id & 1u) == 0)
                return -RD_PERR_SHORT_HEADER;
            w = put(w, "HHHL");
        } else
            return -RD_PERR_HEADER;
    } else if (cfg->coding == RD_CODING_TUPSOOK) {
        w = put(w, "YXXXY");
    } else if (cfg->coding == RD_CODING_UPSOOK || cfg->coding == RD_CODING_UFSOOK) {
        w = put(w, "FM");
    } else if (cfg->coding == RD_CODING_LOOKUP) {
        w = put(w, "1110");
    }
    if (cfg->coding >= RD_CODING_RUPSOOK && cfg->coding <= RD_CODING_LOOKUP) {
        for (int b = cfg->id_bits - 1; b >= 0; b--) { /* MSB first */
            unsigned bit = (cfg->beacon_id >> b) & 1u;
            switch (cfg->coding) {
            case RD_CODING_RUPSOOK: /* eq. 5.1 */
                w = put(w, bit ? "HL" : "LH");
                break;
            case RD_CODING_TUPSOOK:
                w = put(w, bit ? "XY" : "YX");
                break;
            case RD_CODING_LOOKUP:
                *w++ = bit ? '1' : '0';
                break;
            default: /* UPSOOK, UFSOOK: MARK = 1, SPACE = 0 */
                *w++ = bit ? 'M' : 'S';
                break;
            }
        }
    }
    *w = '\0';
    int n = (int)(w - out);
    if (cfg->coding == RD_CODING_LOOKUP && lookup_header_repeats(out, n)) {
        out[0] = '\0';
        return -RD_PERR_LOOKUP_ID;
    }
    return n;
}

int rd_encode_length(const rd_config *cfg) {
    char buf[RD_MAX_SYMBOLS + 1];
    return rd_encode(cfg, buf);
}

const char *rd_coding_name(uint8_t coding) {
    static const char *const names[] = {"off",    "steady", "rupsook", "tupsook",
                                        "upsook", "ufsook", "lookup",  "spb"};
    return coding < sizeof names / sizeof names[0] ? names[coding] : "?";
}

const char *rd_header_name(uint8_t header) {
    return header == RD_HEADER_LONG ? "long" : header == RD_HEADER_SHORT ? "short" : "?";
}

const char *rd_keys_name(uint8_t keys) {
    return keys == RD_KEYS_BOTH       ? "both"
           : keys == RD_KEYS_RING     ? "ring"
           : keys == RD_KEYS_RING_DOT ? "ring_dot"
                                      : "?";
}
