# port/avr/avr_can.mk (read after avr.mk) - the CAN variant on the ATmega328P: the core built with
# RD_BUS_CAN (CANopen, no Modbus) and the MCP2515 driver -> $(BUILD)/avr/beacon-can.elf, .hex.
# Reports flash, static RAM and worst-case stack like the RS-485 build and fails when it does not fit.
AVR_CAN_SRCS = $(AVR_DIR)/main.c $(AVR_DIR)/edge_arm.c $(AVR_DIR)/mcp2515.c \
               $(filter-out %/host_%.c,$(CAN_CORE_SRCS))
AVR_CAN_OBJS = $(patsubst $(FW)/%.c,$(AVR_OUT)/can/%.o,$(AVR_CAN_SRCS)) $(AVR_OUT)/can/early_init.o
AVR_CAN_CFLAGS = $(AVR_CFLAGS) -DRD_BUS_CAN \
                 -DRD_CO_DEFAULT_BITRATE=$(call board_value,RD_BOARD_CAN_BITRATE)UL
# Prologues and epilogues as calls (-mcall-prologues) make the CAN code fit the flash; not in the
# code that runs from the compare interrupts, whose cycles the HF limits are measured with.
AVR_CAN_TIMED = $(AVR_DIR)/edge_arm.c $(FW)/core/edgegen.c $(FW)/core/app.c

.PHONY: avr-can avr-can-report
all: $(AVR_OUT)/beacon-can.hex avr-can-report
avr-can: $(AVR_OUT)/beacon-can.hex avr-can-report

$(AVR_OUT)/can/%.o: $(FW)/%.c $(FW)/port/gen/board.h $(wildcard $(FW)/core/*.h $(FW)/core/gen/*.h $(AVR_DIR)/*.h)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CAN_CFLAGS) $(if $(filter $<,$(AVR_CAN_TIMED)),,-mcall-prologues) -c $< -o $@

$(AVR_OUT)/beacon-can.elf: $(AVR_CAN_OBJS)
	$(AVR_CC) $(AVR_LDFLAGS) -o $@ $^

$(AVR_OUT)/beacon-can.hex: $(AVR_OUT)/beacon-can.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom -R .fuse -R .lock -R .signature $< $@.tmp && mv $@.tmp $@

avr-can-report: $(AVR_OUT)/beacon-can.elf
	@echo "CAN variant (beacon-can.elf):"
	@$(AVR_PY) $(FW)/tools/stack_depth.py --elf $< --su-dir $(AVR_OUT)/can \
	    --flash-limit $(AVR_FLASH_LIMIT) --ram $(AVR_RAM_BYTES) --tables rd_od_rows
