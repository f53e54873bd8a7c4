/* eeprom_file.c - see eeprom_file.h. */
#define _POSIX_C_SOURCE 200809L
#include "eeprom_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int fail(rh_eeprom_file *e, const char *what) {
    fprintf(stderr, "%s: %s: %s\n", e->prog, e->path, what);
    if (e->fd >= 0)
        close(e->fd);
    e->fd = -1;
    return -1;
}

int rh_eeprom_file_open(rh_eeprom_file *e, const char *prog, const char *path, uint8_t *image,
                        size_t size) {
    e->fd = -1;
    e->prog = prog;
    e->path[0] = '\0';
    memset(image, 0xFF, size);
    if (!path)
        return 0;
    snprintf(e->path, sizeof e->path, "%s", path);
    e->fd = open(path, O_RDWR | O_CREAT, 0644);
    if (e->fd < 0) {
        fprintf(stderr, "%s: %s: cannot open EEPROM file: %s\n", prog, path, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(e->fd, &st) != 0 || !S_ISREG(st.st_mode))
        return fail(e, "EEPROM file is not a regular file");
    if (st.st_size == 0) { /* new file: an erased EEPROM */
        if (pwrite(e->fd, image, size, 0) != (ssize_t)size)
            return fail(e, "cannot initialise EEPROM file");
    } else if ((size_t)st.st_size != size) {
        char msg[96];
        snprintf(msg, sizeof msg, "EEPROM file has %lld bytes, expected %zu", (long long)st.st_size,
                 size);
        return fail(e, msg);
    } else if (pread(e->fd, image, size, 0) != (ssize_t)size) {
        return fail(e, "cannot read EEPROM file");
    }
    return 0;
}

int rh_eeprom_file_write(rh_eeprom_file *e, size_t addr, const uint8_t *bytes, size_t n) {
    if (e->fd < 0 || n == 0)
        return 0;
    if (pwrite(e->fd, bytes, n, (off_t)addr) != (ssize_t)n) {
        fprintf(stderr, "%s: %s: EEPROM write failed: %s\n", e->prog, e->path, strerror(errno));
        return -1;
    }
    return 0;
}

int rh_eeprom_file_sync(rh_eeprom_file *e, const uint8_t *image, uint8_t *stored, size_t size) {
    int rc = 0;
    for (size_t i = 0; i < size; i++)
        if (image[i] != stored[i]) {
            if (rh_eeprom_file_write(e, i, &image[i], 1) != 0)
                rc = -1;
            stored[i] = image[i];
        }
    return rc;
}

void rh_eeprom_file_close(rh_eeprom_file *e) {
    if (e->fd >= 0)
        close(e->fd);
    e->fd = -1;
}
