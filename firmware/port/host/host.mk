# port/host/host.mk - native build of the beacon: build/host/beacon-sim (see beacon_sim.c --help).
HOST_DIR      := $(FW)/port/host
HOST_SIM      := $(BUILD)/host/beacon-sim
HOST_SIM_SRCS := $(HOST_DIR)/beacon_sim.c $(HOST_DIR)/host_beacon.c $(HOST_DIR)/host_bus.c \
                 $(HARNESS_SRCS)

.PHONY: beacon-sim
all: $(HOST_SIM)
beacon-sim: $(HOST_SIM)

$(HOST_SIM): $(HOST_SIM_SRCS) $(wildcard $(HOST_DIR)/*.h) $(HARNESS_HDRS) $(HOST_CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -I$(HOST_DIR) -I$(HARNESS_DIR) -o $@ $(HOST_SIM_SRCS) $(HOST_CORE_LIB) -lm
