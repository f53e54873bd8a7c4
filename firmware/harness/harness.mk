# harness/harness.mk - what beacon-sim and beacon-avrsim share (trace writer, pty, EEPROM file,
# common options). Both link these sources; they depend on nothing in the firmware core.
HARNESS_DIR  := $(FW)/harness
HARNESS_SRCS := $(HARNESS_DIR)/trace_writer.c $(HARNESS_DIR)/pty.c $(HARNESS_DIR)/eeprom_file.c \
                $(HARNESS_DIR)/sim_options.c $(HARNESS_DIR)/serial_number.c $(HARNESS_DIR)/beacon_paths.c
HARNESS_HDRS := $(wildcard $(HARNESS_DIR)/*.h)
