/* simnote.h - configuration notes for the simavr harness.
 *
 * The port writes a text line "key=value key=value ...\n" byte by byte to GPIOR2 whenever the
 * transmitted program changes. On hardware GPIOR2 is an unused general-purpose register, so the
 * same binary runs on a board; the harness (firmware/sim) turns the newest line into the edge
 * trace's header. Writing 0xDE into GPIOR2 from outside is the test build's hang trigger, so the
 * note never contains that byte (it is plain ASCII).
 */
#ifndef RD_AVR_SIMNOTE_H
#define RD_AVR_SIMNOTE_H

#include "app.h"

void rd_avr_sim_note_config(rd_app *app);
/* 1 when the program changed since the last note. */
uint8_t rd_avr_sim_note_due(const rd_app *app);

#endif
