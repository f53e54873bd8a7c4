/* can_bus.c - the simulated CAN bus (see can_bus.h). */
#include "can_bus.h"

#include <string.h>

void rh_can_init(rh_can_bus *b, int count, uint32_t tick_hz, rh_can_deliver deliver, void *ctx) {
    memset(b, 0, sizeof *b);
    b->count = count;
    b->tick_hz = tick_hz;
    b->deliver = deliver;
    b->ctx = ctx;
    b->host = count - 1;
}

int rh_can_bus_off(const rh_can_bus *b, int node, uint64_t t) {
    const rh_can_node *n = &b->node[node];
    return t >= n->bus_off_from && t < n->bus_off_until;
}

void rh_can_send(rh_can_bus *b, int node, const rd_can_frame *f, uint64_t now) {
    rh_can_node *n = &b->node[node];
    if (rh_can_bus_off(b, node, now) || n->tail - n->head >= RH_CAN_QUEUE) {
        b->queue_drops++;
        return;
    }
    n->q[n->tail++ & (RH_CAN_QUEUE - 1)] = *f;
}

static int same_frame(const rd_can_frame *a, const rd_can_frame *c) {
    return a->id == c->id && a->dlc == c->dlc && a->rtr == c->rtr &&
           (a->rtr || memcmp(a->data, c->data, a->dlc) == 0);
}

/* Bits of a standard data frame with worst-case stuffing, plus the interframe space. */
static uint32_t frame_bits(const rd_can_frame *f) {
    uint32_t payload = f->rtr ? 0u : 8u * f->dlc;
    uint32_t stuffed = 34u + payload; /* SOF .. CRC: the part bit stuffing applies to */
    return stuffed + (stuffed - 1u) / 4u + 13u;
}

static uint64_t ticks_of_bits(const rh_can_bus *b, uint32_t bits, uint32_t bitrate) {
    return ((uint64_t)bits * b->tick_hz + bitrate - 1u) / bitrate;
}

/* Start the next frame at tick `now` if any node has one. */
static void arbitrate(rh_can_bus *b, uint64_t now) {
    int win = -1;
    for (int i = 0; i < b->count; i++) {
        rh_can_node *n = &b->node[i];
        if (n->head == n->tail)
            continue;
        if (rh_can_bus_off(b, i, now) || n->bitrate == 0) { /* bus-off or off the bus */
            b->queue_drops += n->tail - n->head;
            n->head = n->tail;
            continue;
        }
        const rd_can_frame *f = &n->q[n->head & (RH_CAN_QUEUE - 1)];
        if (win < 0 || f->id < b->flight.id) {
            win = i;
            b->flight = *f;
        }
    }
    if (win < 0)
        return;
    uint32_t rate = b->node[win].bitrate;
    for (int i = 0; i < b->count; i++) {
        rh_can_node *n = &b->node[i];
        b->senders[i] = (uint8_t)(n->head != n->tail && n->bitrate == rate &&
                                  same_frame(&n->q[n->head & (RH_CAN_QUEUE - 1)], &b->flight));
    }
    b->busy = 1;
    b->bitrate = rate;
    b->end_tick = now + ticks_of_bits(b, frame_bits(&b->flight), rate);
}

static void pop(rh_can_bus *b, int i) {
    b->node[i].head++;
    b->node[i].retries = 0;
}

/* The frame in flight ends at b->end_tick. */
static void finish(rh_can_bus *b) {
    uint64_t t = b->end_tick;
    b->busy = 0;
    b->frames++;
    if (b->error_every && b->frames % b->error_every == 0) {
        /* an error frame destroys it: everyone discards it, the senders retry after 20 bits */
        b->error_frames++;
        b->end_tick = t + ticks_of_bits(b, 20, b->bitrate);
        b->busy = 2; /* the error frame itself occupies the bus */
        return;
    }
    int acked = 0;
    for (int i = 0; i < b->count; i++)
        if (!b->senders[i] && b->node[i].bitrate == b->bitrate && !rh_can_bus_off(b, i, t))
            acked = 1;
    if (!acked) {
        b->unacked++;
        for (int i = 0; i < b->count; i++)
            if (b->senders[i] && ++b->node[i].retries >= RH_CAN_MAX_RETRIES)
                pop(b, i);
        return;
    }
    for (int i = 0; i < b->count; i++)
        if (b->senders[i])
            pop(b, i);
    for (int i = 0; i < b->count; i++) {
        if (b->senders[i] || b->node[i].bitrate != b->bitrate || rh_can_bus_off(b, i, t))
            continue;
        if (i == b->host && b->drop_every && b->frames % b->drop_every == 0) {
            b->host_drops++;
            continue;
        }
        b->deliver(b->ctx, i, &b->flight, t);
    }
}

uint64_t rh_can_next(const rh_can_bus *b, uint64_t now) {
    if (b->busy)
        return b->end_tick;
    for (int i = 0; i < b->count; i++)
        if (b->node[i].head != b->node[i].tail)
            return now;
    return UINT64_MAX;
}

void rh_can_run(rh_can_bus *b, uint64_t t) {
    for (;;) {
        if (b->busy) {
            if (b->end_tick > t)
                return;
            uint64_t end = b->end_tick;
            if (b->busy == 2)
                b->busy = 0; /* error frame over */
            else
                finish(b);
            if (!b->busy)
                arbitrate(b, end);
            continue;
        }
        arbitrate(b, t);
        if (!b->busy)
            return;
    }
}
