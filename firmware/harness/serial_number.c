/* serial_number.c - serial numbers of simulated beacons, see serial_number.h. */
#include "serial_number.h"

#include <stdlib.h>

static uint64_t mix(uint64_t z) { /* splitmix64 finaliser: nearby inputs give unrelated serials */
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

uint64_t rh_serial_default(const char *path, int index) {
    uint64_t h = 0xCBF29CE484222325ull; /* FNV-1a of the path */
    for (const char *p = path ? path : ""; *p; p++)
        h = (h ^ (uint8_t)*p) * 0x100000001B3ull;
    return mix(h ^ (uint64_t)index);
}

int rh_serial_provision(rh_eeprom_file *file, uint8_t *image, size_t offset, uint64_t serial) {
    for (size_t i = 0; i < RH_SERIAL_BYTES; i++)
        if (image[offset + i] != 0xFF)
            return 0;
    for (size_t i = 0; i < RH_SERIAL_BYTES; i++)
        image[offset + i] = (uint8_t)(serial >> (8u * (RH_SERIAL_BYTES - 1u - i)));
    if (file && rh_eeprom_file_write(file, offset, image + offset, RH_SERIAL_BYTES) != 0)
        return -1;
    return 1;
}

int rh_serial_parse(const char *s, uint64_t *out) {
    char *end;
    if (s[0] == '0' && (s[1] == 'x' || s[1] == 'X'))
        s += 2;
    if (!*s || *s == '-' || *s == '+')
        return 0;
    size_t n = 0;
    while (s[n])
        n++;
    if (n > 16)
        return 0;
    unsigned long long v = strtoull(s, &end, 16);
    if (*end)
        return 0;
    *out = (uint64_t)v;
    return 1;
}
