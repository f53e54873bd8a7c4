/* pty.c - see pty.h. */
#define _XOPEN_SOURCE 600
#define _DEFAULT_SOURCE
#include "pty.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int rh_pty_open(rh_pty *p, const char *prog, int raw) {
    p->master_fd = -1;
    p->slave_name[0] = '\0';
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) {
        fprintf(stderr, "%s: cannot create a pseudo-terminal: %s\n", prog, strerror(errno));
        if (fd >= 0)
            close(fd);
        return -1;
    }
    const char *name = ptsname(fd);
    if (!name || strlen(name) >= sizeof p->slave_name) {
        fprintf(stderr, "%s: cannot name the pseudo-terminal\n", prog);
        close(fd);
        return -1;
    }
    strcpy(p->slave_name, name);
    int s = open(name, O_RDWR | O_NOCTTY);
    if (s < 0 || tcgetattr(s, &p->fresh) != 0) {
        fprintf(stderr, "%s: %s: cannot open the pseudo-terminal: %s\n", prog, name,
                strerror(errno));
        if (s >= 0)
            close(s);
        close(fd);
        return -1;
    }
    if (raw) {
        struct termios t = p->fresh;
        cfmakeraw(&t);
        tcsetattr(s, TCSANOW, &t);
    }
    close(s);
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    p->master_fd = fd;
    return 0;
}

void rh_pty_announce(const rh_pty *p) {
    printf("pty: %s\n", p->slave_name);
    fflush(stdout);
}

int rh_pty_host_attached(const rh_pty *p) {
    if (p->master_fd < 0)
        return 0;
    struct pollfd pfd = {.fd = p->master_fd, .events = POLLIN};
    return !(poll(&pfd, 1, 0) > 0 && (pfd.revents & POLLHUP));
}

void rh_pty_restore_fresh(rh_pty *p) {
    struct termios t;
    if (p->master_fd < 0 || tcgetattr(p->master_fd, &t) != 0)
        return;
    if (t.c_iflag != p->fresh.c_iflag || t.c_oflag != p->fresh.c_oflag ||
        t.c_cflag != p->fresh.c_cflag || t.c_lflag != p->fresh.c_lflag)
        tcsetattr(p->master_fd, TCSANOW, &p->fresh);
}

ssize_t rh_pty_read(rh_pty *p, void *buf, size_t n) {
    if (p->master_fd < 0)
        return -1;
    ssize_t got = read(p->master_fd, buf, n);
    if (got > 0)
        return got;
    if (got < 0 && (errno == EAGAIN || errno == EINTR))
        return 0;
    return -1; /* EIO: nobody has the slave side open */
}

ssize_t rh_pty_write(rh_pty *p, const void *buf, size_t n) {
    if (p->master_fd < 0)
        return -1;
    ssize_t put = write(p->master_fd, buf, n);
    if (put >= 0)
        return put;
    return errno == EAGAIN || errno == EINTR ? 0 : -1;
}

void rh_pty_close(rh_pty *p) {
    if (p->master_fd >= 0)
        close(p->master_fd);
    p->master_fd = -1;
}
