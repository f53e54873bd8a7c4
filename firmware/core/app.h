/* app.h - the beacon application: commissioning + program + edge generator for both LEDs.
 *
 * The port calls rd_app_init() once, rd_app_rx() for every UART byte (the CAN variant, built with
 * RD_BUS_CAN: rd_app_can_rx() for every frame), rd_app_poll() from its main loop and
 * rd_app_next_edge() from each channel's compare interrupt. The live configuration comes from the
 * commissioning code (rd_comm: EEPROM load, Modbus, apply/save; rd_co, canopen.h, on CAN); the
 * application turns it into a program (program.h) in one of three program slots and both channels
 * walk that program with their own edge generator (edgegen.h).
 *
 * Packet-boundary switching. A new program (apply, identify start, identify end) never interrupts
 * a packet: the first channel to reach a packet boundary (the "leader") decides which program the
 * next packet uses and records the decision per packet number; the other channel, reaching the same
 * boundary later in call order, takes the recorded decision. Both channels therefore switch at the
 * same tick, and the new program's tick 0 is that boundary's tick (SPEC §4).
 *
 * Concurrency (AVR): rd_app_next_edge() and rd_app_take_hf_run() run in interrupt context,
 * rd_app_poll() in the main loop. They share only single bytes (pending, lead_pkt, busy_mask): the
 * main loop prepares a program in a slot no channel uses and then publishes it with one byte write
 * to `pending`. Calls for the two channels must not preempt each other (the AVR port makes them all
 * from one non-reentrant interrupt handler).
 */
#ifndef RD_APP_H
#define RD_APP_H

#include <stdint.h>

#include "edgegen.h"
#include "port.h"
#include "program.h"
#include "registers.h"
#ifdef RD_BUS_CAN /* CAN variant: the CANopen node (canopen.h) serves commissioning */
#include "canopen.h"
typedef rd_co rd_app_comm;
#else
#include "commission.h"
typedef rd_comm rd_app_comm;
#endif

#define RD_APP_SLOTS 3 /* live config, identify, and one being prepared */
/* Packet decisions kept for the trailing channel (power of two): the two channels may be at most
 * RD_APP_HISTORY - 1 packets apart, i.e. a port may fetch a few edges ahead per channel. */
#define RD_APP_HISTORY 8

/* Bits of the application status (the `app_status` input register). The high byte holds the
 * RD_PERR_* code of the live config when it could not be transmitted. */
enum {
    RD_APP_ST_RUNNING = 1,        /* the live config is being transmitted */
    RD_APP_ST_IDENTIFY = 2,       /* the identify blink is on */
    RD_APP_ST_PENDING = 4,        /* a new program waits for its packet boundary */
    RD_APP_ST_CONFIG_INVALID = 8, /* the live config fails rd_program_check: LEDs off */
};

typedef struct rd_app_ch {
    rd_eg eg;
    uint8_t slot; /* program slot of the packet this channel is generating */
    uint8_t pkt;  /* number of that packet, mod 256 */
} rd_app_ch;

typedef struct rd_app {
    const rd_port *port;
    uint32_t tick_hz;
    rd_config live; /* the configuration rd_comm made live */
    rd_app_comm comm;
    rd_program prog[RD_APP_SLOTS];
    uint16_t limit[RD_APP_SLOTS]; /* packets to run before then_slot takes over; 0: forever */
    uint8_t then_slot[RD_APP_SLOTS];
    rd_app_ch ch[RD_CHANNELS];
    /* decided by the leading channel (interrupt context) */
    uint8_t hist_slot[RD_APP_HISTORY]; /* slot of packet n at [n % RD_APP_HISTORY] */
    uint8_t hist_restart[RD_APP_HISTORY];
    uint16_t lead_count; /* packets of the current program started so far */
    /* shared between main loop and interrupts: single bytes only */
    volatile uint8_t pending;   /* slot + 1 of the program for the next boundary; 0: none */
    volatile uint8_t lead_pkt;  /* highest packet number a channel has started */
    volatile uint8_t busy_mask; /* slots the channels use or will use */
    /* main loop only */
    uint8_t cfg_slot;      /* slot holding the live config's program */
    uint8_t identify_slot; /* slot of the last identify program (valid while identifying) */
    uint8_t want;          /* deferred work: 1 apply, 2 identify */
    uint8_t program_error; /* RD_PERR_* of the live config (0: ok) */
    uint16_t status;       /* last value given to rd_comm_set_status() */
} rd_app;

/* Loads the configuration (rd_comm_init), builds its program; program tick 0 = timer tick 0. */
void rd_app_init(rd_app *app, const rd_port *port);

#ifdef RD_BUS_CAN
/* CAN variant: every received frame, from the main loop (the ISR only queues frames). */
void rd_app_can_rx(rd_app *app, const rd_can_frame *f);
#else
/* Every received UART byte with its arrival time (µs, wrapping). Call it from the main loop, never
 * from the RX interrupt: it may complete a frame and send the reply (the ISR only queues bytes). */
void rd_app_rx(rd_app *app, uint8_t byte, uint32_t t_us);
#endif

/* Main-loop step: commissioning, then any program change waiting for a free slot. */
void rd_app_poll(rd_app *app, uint32_t now_us);

/* Next level change of `channel` (RD_CH_RING / RD_CH_DOT): absolute timer tick (wrapping) and
 * level. The first edge of every packet is returned even when the level stays the same. */
rd_edge rd_app_next_edge(rd_app *app, uint8_t channel);

/* Right after rd_app_next_edge(app, channel): how many further HF toggles follow that edge inside
 * the current HF symbol (0 if none), each *half_period ticks after the previous one with
 * alternating levels; the channel's generator skips them, so the next rd_app_next_edge() returns
 * the event after the run. Lets a port make a whole HF run from its compare hardware without a core
 * call per toggle (the AVR port). A run never crosses a symbol end, so packet-boundary switching is
 * unchanged. Ports that never call it get every toggle from rd_app_next_edge() (the host port). */
uint16_t rd_app_take_hf_run(rd_app *app, uint8_t channel, uint16_t *half_period);

/* Application status bits (RD_APP_ST_*, error code in the high byte). */
uint16_t rd_app_status(const rd_app *app);

/* The program of the packet channel `channel` is generating (for traces and tests). */
static inline const rd_program *rd_app_program(const rd_app *app, uint8_t channel) {
    return &app->prog[app->ch[channel].slot];
}

#endif
