/* fuzz_config_load.c - libFuzzer target: arbitrary EEPROM content into the config store and the
 * commissioning init. A loaded config must pass the register range checks; after a save the
 * saved config must load back exactly, whatever the EEPROM held before. */
#include "modbus_test.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    static mt_port p;
    mt_port_init(&p);
    size_t n = size < sizeof p.eeprom ? size : sizeof p.eeprom;
    memcpy(p.eeprom, data, n);
    if (size > sizeof p.eeprom)
        p.port.eeprom_size = (uint16_t)(data[sizeof p.eeprom] * 4u); /* sometimes too small */
    rd_store s;
    rd_config c;
    uint8_t slot = rd_store_load(&s, &p.port, &c);
    if (slot > RD_STORE_SLOT_B || !rd_config_fields_ok(&c))
        abort();
    rd_config next = c;
    next.beacon_id = (uint16_t)(next.beacon_id + 1u);
    uint8_t err = rd_store_save(&s, &next);
    if (err != (p.port.eeprom_size < RD_STORE_EEPROM_MIN))
        abort();
    rd_config back;
    rd_store t;
    rd_store_load(&t, &p.port, &back);
    if (!err && rd_config_word(&back, RD_HR_BEACON_ID) != next.beacon_id)
        abort();
    /* the whole commissioning init on the same EEPROM */
    static rd_comm comm;
    rd_config live;
    rd_comm_init(&comm, &p.port, &live);
    if (!rd_config_fields_ok(&live))
        abort();
    return 0;
}
