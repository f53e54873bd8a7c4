# port/host/host_can.mk - build/host/beacon-sim-can: the CAN variant on a simulated CAN bus with
# an SLCAN adapter (can_sim.c; `beacon-sim --can` runs it).
HOST_CAN_SIM      := $(BUILD)/host/beacon-sim-can
HOST_CAN_SIM_SRCS := $(HOST_DIR)/can_sim.c $(HOST_DIR)/host_beacon.c $(HARNESS_SRCS) $(CAN_HARNESS_SRCS)

.PHONY: beacon-sim-can
all: $(HOST_CAN_SIM)
beacon-sim-can: $(HOST_CAN_SIM)

$(HOST_CAN_SIM): $(HOST_CAN_SIM_SRCS) $(wildcard $(HOST_DIR)/*.h) $(HARNESS_HDRS) $(HOST_CAN_CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -DRD_BUS_CAN -I$(HOST_DIR) -I$(HARNESS_DIR) -o $@ $(HOST_CAN_SIM_SRCS) $(HOST_CAN_CORE_LIB) -lm
