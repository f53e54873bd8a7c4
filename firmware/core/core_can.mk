# core/core_can.mk (read after core.mk) - the CAN variant of the core: with RD_BUS_CAN the
# CANopen node of canopen.h serves commissioning in place of the Modbus server.
#   CAN_CORE_SRCS      core sources of the CAN variant (no Modbus RTU, no FC 65)
#   HOST_CAN_CORE_LIB  that core built for the host (CANopen tests, beacon-sim-can)
CAN_MODBUS_ONLY    := $(addprefix $(CORE_DIR)/,modbus_rtu.c commission.c serial_ops.c)
CAN_CORE_SRCS      := $(filter-out $(CAN_MODBUS_ONLY),$(CORE_SRCS))
HOST_CAN_CORE_OBJS := $(patsubst $(CORE_DIR)/%.c,$(BUILD)/host/core-can/%.o,$(CAN_CORE_SRCS))
HOST_CAN_CORE_LIB  := $(BUILD)/host/libringdot_core_can.a

$(CORE_DIR)/gen/canopen_od.h: $(ROOT)/protocol/registers.yaml
	cd $(ROOT) && $(PYTHON) -m ringdot.codegen >/dev/null && touch $@

$(BUILD)/host/core-can/%.o: $(CORE_DIR)/%.c $(CORE_HDRS) $(CORE_DIR)/gen/registers.h $(CORE_DIR)/gen/canopen_od.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -DRD_BUS_CAN -c -o $@ $<

$(HOST_CAN_CORE_LIB): $(HOST_CAN_CORE_OBJS)
	@rm -f $@
	ar rcs $@ $^
