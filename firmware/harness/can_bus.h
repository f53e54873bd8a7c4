/* can_bus.h - a simulated classic CAN bus (11-bit identifiers) in virtual timer ticks.
 *
 * Every node (the beacons and the host's adapter) has a transmit queue. When the bus is idle the
 * head frames of all nodes arbitrate: the lowest identifier wins, and nodes whose head frames are
 * identical (identifier, length, data) send them at the same time as one frame (as fastscan
 * answers of several LSS slaves do). A frame occupies the bus for its bit count (with worst-case
 * stuffing) at the bus bit rate and reaches every other node running at that rate when it ends.
 * A frame nobody acknowledges is retried, at most RH_CAN_MAX_RETRIES times.
 *
 * Faults for tests: every n-th frame destroyed by an error frame (retried, as CAN does), every
 * n-th frame lost on its way into the host adapter (its receive buffer overflowed), and a node
 * forced bus-off for a time window (it neither sends nor receives; frames it queues are lost).
 */
#ifndef RD_HARNESS_CAN_BUS_H
#define RD_HARNESS_CAN_BUS_H

#include <stdint.h>

#include "port.h"

#define RH_CAN_MAX_NODES 129 /* 127 beacons would do; one more for the adapter */
#define RH_CAN_QUEUE 16      /* frames per transmit queue (power of two) */
#define RH_CAN_MAX_RETRIES 16

typedef struct rh_can_node {
    rd_can_frame q[RH_CAN_QUEUE];
    uint32_t head, tail;
    uint32_t bitrate; /* the controller's rate; frames pass only between equal rates */
    uint8_t retries;  /* of the head frame */
    uint64_t bus_off_from, bus_off_until; /* ticks; equal: never */
} rh_can_node;

/* Called for every frame a node receives (`node` is the receiver) at tick `t`. */
typedef void (*rh_can_deliver)(void *ctx, int node, const rd_can_frame *f, uint64_t t);

typedef struct rh_can_bus {
    int count; /* nodes */
    rh_can_node node[RH_CAN_MAX_NODES];
    uint32_t tick_hz;
    uint32_t bitrate; /* rate of the frame in flight */
    int host;         /* index of the adapter node (frames lost by drop_every are its only) */
    /* the frame in flight */
    int busy;
    uint64_t end_tick;
    rd_can_frame flight;
    uint8_t senders[RH_CAN_MAX_NODES];
    /* faults */
    uint32_t error_every, drop_every; /* 0: never */
    /* counters */
    uint64_t frames, error_frames, host_drops, queue_drops, unacked;
    rh_can_deliver deliver;
    void *ctx;
} rh_can_bus;

void rh_can_init(rh_can_bus *b, int count, uint32_t tick_hz, rh_can_deliver deliver, void *ctx);

/* Node `node` queues `f` at tick `now` (lost if the queue is full or the node is bus-off). */
void rh_can_send(rh_can_bus *b, int node, const rd_can_frame *f, uint64_t now);

/* The tick of the next bus event (a frame ending, or now if one can start), UINT64_MAX: idle. */
uint64_t rh_can_next(const rh_can_bus *b, uint64_t now);

/* Runs the bus up to tick `t`: ends the frame in flight (delivering it), starts the next. */
void rh_can_run(rh_can_bus *b, uint64_t t);

/* 1 if `node` is bus-off at tick t */
int rh_can_bus_off(const rh_can_bus *b, int node, uint64_t t);

#endif
