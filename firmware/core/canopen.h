/* canopen.h - the beacon as a CANopen slave (CiA 301, LSS per CiA 305): the commissioning API of
 * the CAN variant, in place of the Modbus server of commission.h. No allocation, no MCU headers.
 *
 *   rd_co_init()  loads the saved config (or the factory defaults) into *live and the CAN settings
 *                 (node-ID, bit timing) from EEPROM, sets the bit rate (port->can_config); with a
 *                 node-ID it sends the boot-up message and enters pre-operational, without one
 *                 (0xFF, factory) it waits for LSS.
 *   rd_co_rx()    every received frame (main loop; the port queues them from its interrupt).
 *   rd_co_poll()  call often: heartbeat, SDO timeout, bit-timing switch; returns RD_EV_* bits.
 *
 * The object dictionary (gen/canopen_od.h, from protocol/registers.yaml) shows every register as
 * an object (holding 0x2000 + address, input 0x2200 + address) through the same rd_regs as the
 * Modbus variant, so unlock, staging, apply/save and ranges behave alike; the credentials objects
 * (0x2300 nonce, 0x2301 unlock response, 0x2302 set key) carry the FC 65 tags (SPEC.md §8.7, §9).
 *
 * Node-ID and bit timing come from LSS only. A new node-ID is pending until NMT reset
 * communication (or, on a node without one, the switch back to LSS waiting); LSS store writes
 * both to EEPROM. A beacon with its own key accepts the store only inside an unlock session
 * (unless it has no stored node-ID yet), so a stranger cannot move it for good.
 * EMCY 0x6300 reports a configuration the program check refused (apply, save, or the live one at
 * boot), 0x5000 an EEPROM failure, 0x0000 the return to no error.
 */
#ifndef RD_CANOPEN_H
#define RD_CANOPEN_H

#include <stdint.h>

#include "canopen_od.h"
#include "config_store.h"
#include "port.h"
#include "regs.h"

#define RD_CO_NODE_UNSET 0xFFu
/* EEPROM: the CAN settings (node-ID, bit timing) as one power-cut-safe value after the
 * credentials counters */
#define RD_CO_NV_SETTINGS (RD_CRED_NV_WEAR + RD_NV_SIZE)
#ifndef RD_CO_DEFAULT_BITRATE
#define RD_CO_DEFAULT_BITRATE 250000UL /* board.yaml can.bitrate overrides it on the AVR */
#endif

/* NMT states as the heartbeat shows them */
enum { RD_NMT_BOOT = 0x00, RD_NMT_STOPPED = 0x04, RD_NMT_OPERATIONAL = 0x05, RD_NMT_PREOP = 0x7F };

/* COB-IDs (function code + node-ID) */
enum {
    RD_CO_COB_NMT = 0x000,
    RD_CO_COB_EMCY = 0x080,
    RD_CO_COB_SDO_TX = 0x580,
    RD_CO_COB_SDO_RX = 0x600,
    RD_CO_COB_HEARTBEAT = 0x700,
    RD_CO_COB_LSS_TX = 0x7E4, /* slave -> master */
    RD_CO_COB_LSS_RX = 0x7E5  /* master -> slave */
};

/* SDO abort codes (CiA 301 §7.2.4.3.17) */
#define RD_SDO_ABORT_TOGGLE 0x05030000UL
#define RD_SDO_ABORT_TIMEOUT 0x05040000UL
#define RD_SDO_ABORT_COMMAND 0x05040001UL
#define RD_SDO_ABORT_WRITE_ONLY 0x06010001UL
#define RD_SDO_ABORT_READ_ONLY 0x06010002UL
#define RD_SDO_ABORT_NO_OBJECT 0x06020000UL
#define RD_SDO_ABORT_LENGTH 0x06070010UL
#define RD_SDO_ABORT_NO_SUB 0x06090011UL
#define RD_SDO_ABORT_VALUE 0x06090030UL
#define RD_SDO_ABORT_GENERAL 0x08000000UL
#define RD_SDO_ABORT_STORE 0x08000020UL /* data cannot be stored (EEPROM) */
#define RD_SDO_ABORT_STATE 0x08000022UL /* present device state: locked, locked out, rate limit */

/* EMCY error codes (CiA 301 table 21) */
enum { RD_EMCY_NONE = 0x0000, RD_EMCY_HARDWARE = 0x5000, RD_EMCY_DATA_SET = 0x6300 };

typedef struct rd_sdo {
    uint8_t state; /* 0 idle, 1 segmented download, 2 segmented upload */
    uint8_t toggle;
    uint8_t len;  /* download: bytes received; upload: bytes of the value */
    uint8_t pos;  /* upload: bytes sent */
    uint8_t want; /* download: size announced (0: not indicated) */
    uint8_t sub;
    uint16_t index;
    uint32_t last_us; /* time of the last request of the transfer */
    uint8_t buf[RD_CO_OD_MAX_SIZE];
} rd_sdo;

typedef struct rd_lss {
    uint8_t configuring;  /* 1: LSS configuration state, 0: waiting */
    uint8_t selective;    /* parts of the LSS address matched so far by switch state selective */
    uint8_t fastscan_pos; /* LSS_Pos of fastscan: the part being scanned (0..3) */
    uint8_t pending_node; /* node-ID set by configure node-ID */
    uint8_t pending_bt;   /* bit timing index set by configure bit timing */
    uint8_t switching;    /* activate bit timing: 1 silent until switch_us, 2 until resume_us */
    uint32_t switch_us, resume_us;
} rd_lss;

typedef struct rd_co {
    rd_regs regs;
    rd_store store;
    const rd_port *port;
    rd_sdo sdo;
    rd_lss lss;
    rd_nv settings;         /* stored node-ID and bit timing */
    uint8_t node_id;        /* active node-ID, RD_CO_NODE_UNSET: none */
    uint8_t bit_timing;     /* active bit timing index (CiA 305 table) */
    uint8_t nmt;            /* RD_NMT_* */
    uint8_t error_register; /* object 0x1001 */
    uint8_t config_invalid; /* the application reported RD_APP_ST_CONFIG_INVALID */
    uint16_t heartbeat_ms;  /* object 0x1017, 0: off */
    uint32_t next_heartbeat_us;
    uint32_t now_us; /* time of the latest poll */
    uint32_t last_poll_us, sub_us, uptime_s;
    uint8_t polled;
    uint8_t events; /* RD_EV_* not yet returned */
} rd_co;

void rd_co_init(rd_co *c, const rd_port *port, rd_config *live);
void rd_co_rx(rd_co *c, const rd_can_frame *f);
uint8_t rd_co_poll(rd_co *c, uint32_t now_us);
uint16_t rd_co_identify_seconds(const rd_co *c);
void rd_co_set_status(rd_co *c, uint16_t app_status_bits);

/* Bit rate of a CiA 305 bit timing index (0 for indexes the beacon does not support: it runs
 * 125, 250 and 500 kbit/s, which the MCP2515 at 8 or 16 MHz makes exactly). */
uint32_t rd_co_bitrate(uint8_t bit_timing);
/* Index of a bit rate, 0xFF if unsupported. */
uint8_t rd_co_bit_timing_of(uint32_t bitrate);

/* For canopen_sdo.c / canopen_lss.c / canopen_objects.c */
void rd_co_send(rd_co *c, uint16_t id, const uint8_t *data, uint8_t dlc);
void rd_co_emcy(rd_co *c, uint16_t code, uint16_t info);
/* NMT reset communication: pending node-ID becomes active, boot-up, pre-operational. */
void rd_co_reset_comm(rd_co *c);
/* Store node-ID and bit timing; 0 or 1 (EEPROM failed). */
uint8_t rd_co_store_settings(rd_co *c, uint8_t node_id, uint8_t bit_timing);
/* 1 if a stored change of the node-ID needs the unlock first (a beacon key is set, no session
 * is open and a node-ID is stored). */
uint8_t rd_co_settings_protected(const rd_co *c);

void rd_sdo_rx(rd_co *c, const rd_can_frame *f);
void rd_sdo_poll(rd_co *c);
void rd_lss_rx(rd_co *c, const rd_can_frame *f);
void rd_lss_poll(rd_co *c);

/* Object access (canopen_objects.c): read into out (returns 0 or an abort code; *len = bytes)
 * or write data[0 .. len-1] (length already checked against the entry). */
uint32_t rd_co_read_object(rd_co *c, const rd_od_entry *e, uint8_t *out, uint8_t *len);
uint32_t rd_co_write_object(rd_co *c, const rd_od_entry *e, const uint8_t *data, uint8_t len);

#endif
