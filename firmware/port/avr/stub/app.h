/* stub/app.h - stand-in for firmware/core/app.h used only while the real core does not exist.
 * Same prototypes as the core's app.h; transmits a fixed RUPSOOK packet with ring/dot keys. */
#ifndef RD_APP_H
#define RD_APP_H

#include <stdint.h>

#include "port.h"

typedef struct rd_app {
    const rd_port *port;
    uint64_t period_q16;       /* symbol period P, 2^-16 tick */
    uint32_t sym[RD_CHANNELS]; /* next symbol index per channel */
    uint8_t level[RD_CHANNELS];
    uint8_t nsym;
    uint8_t pattern[32]; /* logical level of each symbol */
    uint16_t beacon_id;
    uint8_t id_bits;
} rd_app;

void rd_app_init(rd_app *app, const rd_port *port);
void rd_app_rx(rd_app *app, uint8_t byte, uint32_t t_us);
void rd_app_poll(rd_app *app, uint32_t now_us);
rd_edge rd_app_next_edge(rd_app *app, uint8_t channel);

#endif
