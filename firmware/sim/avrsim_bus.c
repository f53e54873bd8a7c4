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
#include <sys/socket.h>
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

/* Starts beacon k (1-based) as a child with `extra` added to its options. Its first stdout line
 * starts with `prefix`: the name of its pty, which is opened; or, with `link`, the child gets one
 * end of a SOCK_SEQPACKET pair (--can-bus-fd) as its lock-step link and says "ready". fd -1 if
 * that failed. */
static void start_beacon(int k, int argc, char **argv, const char *prefix, const char *extra,
                         int link) {
    int pipefd[2], sv[2] = {-1, -1};
    if (pipe(pipefd) != 0 || (link && socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv) != 0))
        avrsim_die("cannot create a pipe", strerror(errno));
    char link_opt[32];
    if (link) {
        snprintf(link_opt, sizeof link_opt, "--can-bus-fd=%d", sv[1]);
        extra = link_opt;
    }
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
        if (link)
            close(sv[0]);
        for (int i = 0; i < k - 1; i++) /* the other beacons' links */
            if (beacons[i].fd >= 0)
                close(beacons[i].fd);
        char **cargv = beacon_argv(argc, argv, k, nbeacons, extra);
        execv("/proc/self/exe", cargv);
        _exit(127);
    }
    close(pipefd[1]);
    if (link)
        close(sv[1]);
    beacon_proc *b = &beacons[k - 1];
    b->pid = pid;
    b->fd = -1;
    char name[256];
    if (read_pty_line(pipefd[0], prefix, name, sizeof name) != 0) {
        fprintf(stderr, "%s: bus: beacon %d did not start\n", PROG, k);
        close(pipefd[0]);
        if (link)
            close(sv[0]);
        return;
    }
    close(pipefd[0]);
    if (link) {
        b->fd = sv[0];
        return;
    }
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
static int start_all(int argc, char **argv, int count, const char *prefix, const char *extra,
                     int link) {
    if (count > MAX_BEACONS)
        rh_usage_error(PROG, "--count: at most 32 beacons on one simulated bus", NULL);
    nbeacons = count;
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    for (int k = 1; k <= count; k++) {
        start_beacon(k, argc, argv, prefix, extra, link);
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
    if (start_all(argc, argv, count, "pty: ", "--rs485", 0) != 0)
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

/* ---- `--can --count N`: N CAN beacons on one lock-step bus behind one SLCAN adapter ----
 *
 * Each beacon is a `beacon-avrsim --can --can-bus-fd F` child: its MCP2515 model talks to this
 * process over a SOCK_SEQPACKET link (can_link_msg, avrsim.h), not a pty. This process is the bus
 * and its clock: it grants every beacon the same next slice of simulated time (SLICE_CYCLES),
 * waits until each has run to it, then passes the frames they sent in it to the host and, at the
 * start of the next slice, to every other beacon, with the host's frames. Every beacon is
 * therefore at the same simulated time whatever share of the CPU it gets, and what the bus does
 * never depends on process scheduling: identical frames (identifier and data equal) of several
 * beacons within MERGE_CYCLES of simulated time are one frame, as the fastscan answers of several
 * LSS slaves to one request win arbitration together on a CAN bus. The simulated clock is paced
 * to the wall clock (the host's timeouts are wall-clock); when the machine cannot keep up it falls
 * behind by at most MAX_LAG_NS and then slips, so host frames still reach the beacons within a
 * slice of being sent. A frame takes one slice (1 ms) to cross the bus. */
#define MERGE_CYCLES (2u * SLICE_CYCLES) /* answers to one frame come within this of each other */
#define MAX_LAG_NS 50000000ULL
#define RECENT_FRAMES 64
#define NEXT_FRAMES 256

typedef struct bus_frame {
    rd_can_frame f;
    uint64_t cycle;
    uint32_t senders; /* bit per beacon that sent it (merged copies); 0: the host */
} bus_frame;

static rh_pty can_host = {.master_fd = -1};
static rh_slcan can_host_slcan;
static bus_frame recent[RECENT_FRAMES]; /* frames on the bus in the last MERGE_CYCLES */
static unsigned nrecent;
static bus_frame next_frames[NEXT_FRAMES]; /* to deliver at the next grant */
static unsigned nnext;
static int linked[MAX_BEACONS]; /* its link is open */
static unsigned long long can_up, can_down, can_merged, can_dropped;

static void link_send(int i, const can_link_msg *m) {
    if (linked[i] && send(beacons[i].fd, m, sizeof *m, MSG_NOSIGNAL) != (ssize_t)sizeof *m)
        linked[i] = 0;
}

static void queue_for_beacons(const rd_can_frame *f, uint32_t senders) {
    if (nnext == NEXT_FRAMES) {
        can_dropped++;
        return;
    }
    next_frames[nnext++] = (bus_frame){*f, 0, senders};
}

static void host_reply(void *ctx, const char *text, size_t n) {
    (void)ctx;
    rh_pty_write(&can_host, text, n);
}

static void host_frame(void *ctx, const rd_can_frame *f) {
    (void)ctx;
    can_down++;
    queue_for_beacons(f, 0);
}

static void host_bitrate(void *ctx, uint32_t rate) {
    (void)ctx; /* every beacon's bus follows the host adapter's bit rate */
    can_link_msg m = {.kind = CAN_LINK_BITRATE, .bitrate = rate};
    for (int i = 0; i < nbeacons; i++)
        link_send(i, &m);
}

static int same_frame(const rd_can_frame *a, const rd_can_frame *b) {
    return a->id == b->id && a->dlc == b->dlc && a->rtr == b->rtr &&
           !memcmp(a->data, b->data, a->dlc);
}

/* Beacon i's controller sent f at `cycle`. */
static void beacon_sent(int i, const rd_can_frame *f, uint64_t cycle) {
    uint32_t me = 1u << i;
    for (unsigned k = 0; k < nrecent; k++) {
        bus_frame *r = &recent[k];
        uint64_t d = cycle > r->cycle ? cycle - r->cycle : r->cycle - cycle;
        if (!(r->senders & me) && d < MERGE_CYCLES && same_frame(&r->f, f)) {
            r->senders |= me;
            can_merged++;
            return;
        }
    }
    if (nrecent == RECENT_FRAMES) {
        memmove(recent, recent + 1, (RECENT_FRAMES - 1) * sizeof recent[0]);
        nrecent--;
    }
    recent[nrecent++] = (bus_frame){*f, cycle, me};
    can_up++;
    if (can_host_slcan.open) {
        char text[32];
        rh_pty_write(&can_host, text, rh_slcan_format(f, text));
    }
    queue_for_beacons(f, me);
}

static void forget_old_frames(uint64_t now) {
    unsigned keep = 0;
    for (unsigned k = 0; k < nrecent; k++)
        if (recent[k].cycle + MERGE_CYCLES > now)
            recent[keep++] = recent[k];
    nrecent = keep;
}

/* Grants every beacon the slice up to `grant` (after the frames queued for it) and takes in what
 * they send until each has reached it or left the bus. */
static void run_slice(uint64_t grant, int count) {
    int reached[MAX_BEACONS] = {0};
    for (int i = 0; i < count; i++) {
        for (unsigned k = 0; k < nnext; k++)
            if (!(next_frames[k].senders & (1u << i))) {
                can_link_msg m = {.kind = CAN_LINK_FRAME, .frame = next_frames[k].f};
                link_send(i, &m);
            }
        can_link_msg g = {.kind = CAN_LINK_GRANT, .cycle = grant};
        link_send(i, &g);
    }
    nnext = 0;
    for (;;) {
        struct pollfd p[MAX_BEACONS];
        int waiting = 0;
        for (int i = 0; i < count; i++) {
            int wait_for = linked[i] && !reached[i];
            p[i] = (struct pollfd){.fd = wait_for ? beacons[i].fd : -1, .events = POLLIN};
            waiting += wait_for;
        }
        if (!waiting || stop_requested)
            return;
        if (poll(p, (nfds_t)count, 100) <= 0)
            continue;
        for (int i = 0; i < count; i++) {
            if (p[i].fd < 0 || !p[i].revents)
                continue;
            can_link_msg m;
            ssize_t n = recv(beacons[i].fd, &m, sizeof m, MSG_DONTWAIT);
            if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
                linked[i] = 0; /* the beacon stopped */
                continue;
            }
            if (n != (ssize_t)sizeof m)
                continue;
            if (m.kind == CAN_LINK_SENT)
                beacon_sent(i, &m.frame, m.cycle);
            else if (m.kind == CAN_LINK_REACHED && m.cycle >= grant)
                reached[i] = 1;
        }
    }
}

int can_bus_run(int argc, char **argv, int count) {
    if (start_all(argc, argv, count, "can-bus: ", NULL, 1) != 0)
        return 1;
    for (int i = 0; i < count; i++)
        linked[i] = 1;
    if (rh_pty_open(&can_host, PROG, 1) != 0) {
        stop_beacons(SIGKILL);
        return 1;
    }
    rh_slcan_init(&can_host_slcan, RD_BOARD_CAN_BITRATE);
    host_bitrate(NULL, RD_BOARD_CAN_BITRATE);
    printf("slcan: %s\n", can_host.slave_name);
    fflush(stdout);
    rh_slcan_io host_io = {NULL, host_reply, host_frame, host_bitrate};
    int running = count, failed = 0;
    uint8_t buf[4096];
    uint64_t grant = 0, wall0 = wall_ns(), slipped_ns = 0;
    while (running > 0) {
        if (stop_requested) {
            stop_beacons(SIGTERM);
            stop_requested = 0;
        }
        ssize_t n;
        while (rh_pty_host_attached(&can_host) && (n = rh_pty_read(&can_host, buf, sizeof buf)) > 0)
            rh_slcan_input(&can_host_slcan, buf, (size_t)n, &host_io);
        grant += SLICE_CYCLES;
        run_slice(grant, count);
        forget_old_frames(grant);
        /* pace: never ahead of the wall clock; at most MAX_LAG_NS behind it */
        uint64_t sim_ns = avrsim_ns(grant), wall = wall_ns() - wall0 - slipped_ns;
        if (sim_ns > wall + 200000u) {
            struct timespec d = {0, (long)(sim_ns - wall)};
            nanosleep(&d, NULL);
        } else if (wall > sim_ns + MAX_LAG_NS) {
            slipped_ns += wall - sim_ns - MAX_LAG_NS;
        }
        reap_beacons(&running, &failed);
    }
    if (!opt.quiet)
        fprintf(stderr,
                "%s: CAN bus: %d beacons, %llu frames from the host, %llu from the beacons "
                "(%llu merged with an identical one), %llu dropped; %.3f s simulated, %.3f s "
                "slipped\n",
                PROG, count, can_down, can_up, can_merged, can_dropped,
                (double)avrsim_ns(grant) / 1e9, (double)slipped_ns / 1e9);
    rh_pty_close(&can_host);
    return failed ? 1 : 0;
}
