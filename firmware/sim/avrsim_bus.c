/* avrsim_bus.c - `beacon-avrsim --count N`: N beacons on one simulated RS-485 bus, offered to the
 * host as one pty (with --can: N CAN beacons behind one SLCAN adapter, at the end of this file).
 *
 * Each beacon is a beacon-avrsim of its own (a child process: one simavr core, its own EEPROM,
 * flash, trace and bus log files, FILE{n} or FILE.k per beacon) started with --rs485, so a byte
 * reaches the bus only while that MCU drives DE (avrsim_uart.c). This process is the bus: what the
 * host writes goes to every beacon's receiver, and what a beacon puts on the bus goes to the host
 * and to every other beacon (their transceivers listen while they do not drive). A collision is
 * two beacons talking in one answer window (between two transmissions of the host: on a
 * master/slave bus only one may answer a request, and two answering the same request overlap on
 * a real line), or two delivering bytes within COLLISION_WINDOW_NS of each other: counted, named
 * on stderr and in the summary. Answer windows, not wall time alone, because a beacon that runs
 * slower than real time (CPU) answers later in wall time than it would on the wire. The bit rate
 * the host sets on the bus pty is set on every beacon's pty too: a beacon whose UART runs at
 * another rate receives nothing of those bytes. The beacons pace themselves to the wall clock (they
 * run on a pty), so wall time is their common time base. A killed bus (a power cut) takes every
 * beacon with it (PR_SET_PDEATHSIG); SIGTERM/SIGINT stop them in order.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avrsim.h"
#include "beacon_paths.h"
#include "pty.h"
#include "slcan.h"

#define MAX_BEACONS 32
#define COLLISION_WINDOW_NS 2000000ULL /* 2 ms: a bus turn-around is never that short */
#define READY_TIMEOUT_MS 30000

typedef struct beacon_proc {
    pid_t pid;
    int fd; /* its pty, opened as its host */
    uint64_t last_byte_ns;
    int exited, status;
} beacon_proc;

static beacon_proc beacons[MAX_BEACONS];
static int nbeacons;
static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

static uint64_t wall_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000ULL + (uint64_t)t.tv_nsec;
}

/* Options whose value names one beacon's file. */
static int per_beacon_file(const char *name) {
    static const char *const names[] = {"trace", "eeprom", "bus-log", "flash", "flash-dump"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!strcmp(name, names[i]))
            return 1;
    return 0;
}

/* argv for beacon k: --count dropped, file options expanded, --serial counted up, `extra` (if
 * not NULL) added. */
static char **beacon_argv(int argc, char **argv, int k, int count, const char *extra) {
    char **out = calloc((size_t)argc + 2, sizeof *out);
    if (!out)
        exit(1);
    int n = 0;
    out[n++] = argv[0];
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--count")) {
            i++;
            continue;
        }
        if (!strncmp(a, "--count=", 8))
            continue;
        if (strncmp(a, "--", 2) != 0) {
            out[n++] = argv[i];
            continue;
        }
        char name[64];
        const char *eq = strchr(a, '='), *value = NULL;
        size_t len = eq ? (size_t)(eq - a - 2) : strlen(a + 2);
        if (len >= sizeof name) {
            out[n++] = argv[i];
            continue;
        }
        memcpy(name, a + 2, len);
        name[len] = '\0';
        int takes = per_beacon_file(name) || !strcmp(name, "serial");
        if (!takes) {
            out[n++] = argv[i];
            continue;
        }
        value = eq ? eq + 1 : (i + 1 < argc ? argv[++i] : "");
        char *v;
        if (!strcmp(name, "serial")) {
            unsigned long long s = strtoull(value, NULL, 16) + (unsigned long long)(k - 1);
            v = malloc(20);
            if (!v)
                exit(1);
            snprintf(v, 20, "%llx", s);
        } else {
            v = rh_beacon_path(value, k, count, -1);
        }
        size_t sz = strlen(name) + strlen(v) + 4;
        char *o = malloc(sz);
        if (!o)
            exit(1);
        snprintf(o, sz, "--%s=%s", name, v);
        out[n++] = o;
    }
    if (extra)
        out[n++] = (char *)extra;
    out[n] = NULL;
    return out;
}

/* Reads the child's 'PREFIX NAME' line (its first stdout line), e.g. "pty: /dev/pts/3". */
static int read_pty_line(int fd, const char *prefix, char *name, size_t n) {
    char line[256];
    size_t len = 0;
    uint64_t deadline = wall_ns() + (uint64_t)READY_TIMEOUT_MS * 1000000ULL;
    while (len + 1 < sizeof line) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        int64_t left = (int64_t)(deadline - wall_ns()) / 1000000;
        if (left <= 0 || poll(&p, 1, (int)left) <= 0)
            return -1;
        ssize_t r = read(fd, line + len, 1);
        if (r <= 0)
            return -1;
        if (line[len] == '\n')
            break;
        len++;
    }
    line[len] = '\0';
    size_t pl = strlen(prefix);
    if (strncmp(line, prefix, pl) != 0)
        return -1;
    snprintf(name, n, "%s", line + pl);
    return 0;
}

/* Starts beacon k (1-based) as a child with `extra` added to its options and opens its pty, whose
 * name it announces in a first line starting with `prefix`; fd -1 if that failed. */
static void start_beacon(int k, int argc, char **argv, const char *prefix, const char *extra) {
    int pipefd[2];
    if (pipe(pipefd) != 0)
        avrsim_die("cannot create a pipe", strerror(errno));
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid < 0)
        avrsim_die("cannot fork", strerror(errno));
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL); /* the bus loses power: so does every beacon */
        if (getppid() != parent)
            _exit(1);
        dup2(pipefd[1], STDOUT_FILENO);
        close(pipefd[0]);
        close(pipefd[1]);
        char **cargv = beacon_argv(argc, argv, k, nbeacons, extra);
        execv("/proc/self/exe", cargv);
        _exit(127);
    }
    close(pipefd[1]);
    beacon_proc *b = &beacons[k - 1];
    b->pid = pid;
    char name[256];
    if (read_pty_line(pipefd[0], prefix, name, sizeof name) != 0) {
        fprintf(stderr, "%s: bus: beacon %d did not start\n", PROG, k);
        b->fd = -1;
        close(pipefd[0]);
        return;
    }
    close(pipefd[0]);
    b->fd = open(name, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (b->fd < 0) {
        fprintf(stderr, "%s: bus: cannot open beacon %d's pty %s\n", PROG, k, name);
        return;
    }
    struct termios t;
    if (tcgetattr(b->fd, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(b->fd, TCSANOW, &t);
    }
}

static void stop_beacons(int sig) {
    for (int i = 0; i < nbeacons; i++)
        if (!beacons[i].exited && beacons[i].pid > 0)
            kill(beacons[i].pid, sig);
}

/* The host's bit rate (its termios on the bus pty) onto every beacon's pty. */
/* Starts the `count` beacon processes of a bus (each announcing itself with `prefix`); on a
 * failure the ones already started are killed and reaped and 1 is returned. */
static int start_all(int argc, char **argv, int count, const char *prefix, const char *extra) {
    if (count > MAX_BEACONS)
        rh_usage_error(PROG, "--count: at most 32 beacons on one simulated bus", NULL);
    nbeacons = count;
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    for (int k = 1; k <= count; k++) {
        start_beacon(k, argc, argv, prefix, extra);
        if (beacons[k - 1].fd < 0) {
            stop_beacons(SIGKILL);
            while (wait(NULL) > 0)
                ;
            return 1;
        }
    }
    return 0;
}

/* Collects beacons that exited; the first one that failed is reported and stops the others. */
static void reap_beacons(int *running, int *failed) {
    int status;
    pid_t pid;
    while ((pid = waitpid(-1, &status, WNOHANG)) > 0)
        for (int i = 0; i < nbeacons; i++)
            if (beacons[i].pid == pid) {
                beacons[i].exited = 1;
                beacons[i].status = status;
                (*running)--;
                if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
                    if (!*failed)
                        fprintf(stderr, "%s: bus: beacon %d stopped (status %d)\n", PROG, i + 1,
                                WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status));
                    *failed = 1;
                    stop_beacons(SIGTERM);
                }
            }
}

static void follow_host_speed(const rh_pty *host) {
    static speed_t last = (speed_t)-1;
    struct termios h, t;
    if (tcgetattr(host->master_fd, &h) != 0 || cfgetospeed(&h) == last)
        return;
    last = cfgetospeed(&h);
    for (int i = 0; i < nbeacons; i++)
        if (!beacons[i].exited && tcgetattr(beacons[i].fd, &t) == 0) {
            cfsetispeed(&t, last);
            cfsetospeed(&t, last);
            tcsetattr(beacons[i].fd, TCSANOW, &t);
        }
}

/* Writes all of buf to fd (a pty; short waits when it is full). */
static void put(int fd, const uint8_t *buf, size_t n) {
    while (n > 0 && fd >= 0) {
        ssize_t w = write(fd, buf, n);
        if (w > 0) {
            buf += w;
            n -= (size_t)w;
        } else if (w < 0 && errno != EAGAIN && errno != EINTR)
            return;
        else {
            struct pollfd p = {.fd = fd, .events = POLLOUT};
            poll(&p, 1, 5);
        }
    }
}

int bus_run(int argc, char **argv, int count) {
    if (!opt.common.uart_pty)
        rh_usage_error(PROG, "--count needs --uart-pty (the bus is offered as a pty)", NULL);
    if (start_all(argc, argv, count, "pty: ", "--rs485") != 0)
        return 1;
    rh_pty host = {.master_fd = -1};
    if (rh_pty_open(&host, PROG, 0) != 0) {
        stop_beacons(SIGKILL);
        return 1;
    }
    rh_pty_announce(&host);

    unsigned long long from_host = 0, from_beacons = 0;
    unsigned collisions = 0;
    int running = count, failed = 0;
    int talker = -1; /* the beacon answering since the host last transmitted, -1: none yet */
    uint8_t buf[4096];
    while (running > 0) {
        if (stop_requested) {
            stop_beacons(SIGTERM);
            stop_requested = 0;
        }
        struct pollfd p[MAX_BEACONS + 1];
        int attached = rh_pty_host_attached(&host);
        if (!attached)
            rh_pty_restore_fresh(&host);
        for (int i = 0; i < count; i++)
            p[i] = (struct pollfd){.fd = beacons[i].exited ? -1 : beacons[i].fd, .events = POLLIN};
        p[count] = (struct pollfd){.fd = attached ? host.master_fd : -1, .events = POLLIN};
        poll(p, (nfds_t)count + 1, 1);
        ssize_t n;
        if (attached && (n = rh_pty_read(&host, buf, sizeof buf)) > 0) {
            follow_host_speed(&host);
            from_host += (unsigned long long)n;
            talker = -1;
            for (int i = 0; i < count; i++)
                if (!beacons[i].exited)
                    put(beacons[i].fd, buf, (size_t)n);
        }
        for (int i = 0; i < count; i++) {
            beacon_proc *b = &beacons[i];
            if (b->exited || !(p[i].revents & POLLIN) || (n = read(b->fd, buf, sizeof buf)) <= 0)
                continue;
            uint64_t now = wall_ns();
            for (int j = 0; j < count; j++)
                if (j != i &&
                    (j == talker || (beacons[j].last_byte_ns &&
                                     now - beacons[j].last_byte_ns < COLLISION_WINDOW_NS))) {
                    collisions++;
                    fprintf(stderr, "%s: bus: collision: beacons %d and %d drive the bus\n", PROG,
                            j + 1, i + 1);
                }
            b->last_byte_ns = now;
            if (talker < 0)
                talker = i;
            from_beacons += (unsigned long long)n;
            if (attached)
                rh_pty_write(&host, buf, (size_t)n);
            for (int j = 0; j < count; j++)
                if (j != i && !beacons[j].exited)
                    put(beacons[j].fd, buf, (size_t)n);
        }
        reap_beacons(&running, &failed);
    }
    if (!opt.quiet)
        fprintf(stderr,
                "%s: bus: %d beacons, %llu bytes from the host, %llu from the beacons, %u "
                "collisions\n",
                PROG, count, from_host, from_beacons, collisions);
    rh_pty_close(&host);
    return failed ? 1 : 0;
}

/* ---- `--can --count N`: N CAN beacons behind one SLCAN adapter ----
 *
 * Each beacon is a `beacon-avrsim --can` child whose pty speaks SLCAN for its MCP2515 model (it
 * and its host are a bus of two). This process is the host of every child and the adapter of the
 * real host: frames a child transmits go to the host and, as frames to send, to every other child
 * (their controllers receive them); frames the host sends go to every child. Identical frames of
 * several beacons within MERGE_WINDOW_NS are one frame on a CAN bus (identifier and data equal:
 * they win arbitration together), e.g. the fastscan answers of several LSS slaves. */
#define MERGE_WINDOW_NS 3000000ULL

static rh_pty can_host = {.master_fd = -1};
static rh_slcan can_host_slcan, can_child_slcan[MAX_BEACONS];
static int can_from; /* child whose output is being parsed */
static rd_can_frame last_up;
static uint64_t last_up_ns;
static unsigned long long can_up, can_down, can_merged;

static void to_children(const rd_can_frame *f, int except) {
    char text[32];
    size_t n = rh_slcan_format(f, text);
    for (int i = 0; i < nbeacons; i++)
        if (i != except && !beacons[i].exited)
            put(beacons[i].fd, (const uint8_t *)text, n);
}

static void host_reply(void *ctx, const char *text, size_t n) {
    (void)ctx;
    rh_pty_write(&can_host, text, n);
}

static void host_frame(void *ctx, const rd_can_frame *f) {
    (void)ctx;
    can_down++;
    to_children(f, -1);
}

static void host_bitrate(void *ctx, uint32_t rate) {
    (void)ctx;
    static const uint32_t codes[] = {10000,  20000,  50000,  100000, 125000,
                                     250000, 500000, 800000, 1000000};
    for (int c = 0; c < 9; c++)
        if (codes[c] == rate) { /* every beacon's adapter follows the host's */
            char cmd[] = {'C', '\r', 'S', (char)('0' + c), '\r', 'O', '\r'};
            for (int i = 0; i < nbeacons; i++)
                if (!beacons[i].exited)
                    put(beacons[i].fd, (const uint8_t *)cmd, sizeof cmd);
        }
}

static void child_reply(void *ctx, const char *text, size_t n) {
    (void)ctx; /* the answers of a child's adapter to this process's commands */
    (void)text;
    (void)n;
}

static void child_frame(void *ctx, const rd_can_frame *f) {
    (void)ctx;
    uint64_t now = wall_ns();
    if (now - last_up_ns < MERGE_WINDOW_NS && f->id == last_up.id && f->dlc == last_up.dlc &&
        f->rtr == last_up.rtr && !memcmp(f->data, last_up.data, f->dlc)) {
        can_merged++;
        return;
    }
    last_up = *f;
    last_up_ns = now;
    can_up++;
    if (can_host_slcan.open) {
        char text[32];
        rh_pty_write(&can_host, text, rh_slcan_format(f, text));
    }
    to_children(f, can_from);
}

int can_bus_run(int argc, char **argv, int count) {
    if (start_all(argc, argv, count, "slcan: ", NULL) != 0)
        return 1;
    for (int k = 1; k <= count; k++) {
        rh_slcan_init(&can_child_slcan[k - 1], RD_BOARD_CAN_BITRATE);
        can_child_slcan[k - 1].open = 1; /* what a child sends is a frame to pass on */
        put(beacons[k - 1].fd, (const uint8_t *)"O\r", 2);
    }
    if (rh_pty_open(&can_host, PROG, 1) != 0) {
        stop_beacons(SIGKILL);
        return 1;
    }
    rh_slcan_init(&can_host_slcan, RD_BOARD_CAN_BITRATE);
    printf("slcan: %s\n", can_host.slave_name);
    fflush(stdout);
    rh_slcan_io host_io = {NULL, host_reply, host_frame, host_bitrate};
    rh_slcan_io child_io = {NULL, child_reply, child_frame, NULL};
    int running = count, failed = 0;
    uint8_t buf[4096];
    while (running > 0) {
        if (stop_requested) {
            stop_beacons(SIGTERM);
            stop_requested = 0;
        }
        struct pollfd p[MAX_BEACONS + 1];
        for (int i = 0; i < count; i++)
            p[i] = (struct pollfd){.fd = beacons[i].exited ? -1 : beacons[i].fd, .events = POLLIN};
        p[count] = (struct pollfd){.fd = can_host.master_fd, .events = POLLIN};
        poll(p, (nfds_t)count + 1, 1);
        ssize_t n;
        while ((n = rh_pty_read(&can_host, buf, sizeof buf)) > 0)
            rh_slcan_input(&can_host_slcan, buf, (size_t)n, &host_io);
        for (int i = 0; i < count; i++) {
            if (beacons[i].exited || !(p[i].revents & POLLIN))
                continue;
            while ((n = read(beacons[i].fd, buf, sizeof buf)) > 0) {
                can_from = i;
                rh_slcan_input(&can_child_slcan[i], buf, (size_t)n, &child_io);
            }
        }
        reap_beacons(&running, &failed);
    }
    if (!opt.quiet)
        fprintf(stderr,
                "%s: CAN bus: %d beacons, %llu frames from the host, %llu from the beacons "
                "(%llu merged with an identical one)\n",
                PROG, count, can_down, can_up, can_merged);
    rh_pty_close(&can_host);
    return failed ? 1 : 0;
}
