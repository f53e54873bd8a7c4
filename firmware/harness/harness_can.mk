# harness/harness_can.mk (read after harness.mk) - what the CAN simulators share: the simulated
# CAN bus and the SLCAN adapter the host talks to.
CAN_HARNESS_SRCS := $(HARNESS_DIR)/can_bus.c $(HARNESS_DIR)/slcan.c
