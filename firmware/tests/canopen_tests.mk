# tests/canopen_tests.mk - the CANopen node of the CAN variant (host build with RD_BUS_CAN).
#   canopen_test  NMT, heartbeat, EMCY, SDO (exact abort codes, malformed frames), LSS (fastscan
#                 of several nodes), credentials objects
CO_TEST_BIN := $(BUILD)/host/tests

$(CO_TEST_BIN)/canopen_test: $(FW)/tests/canopen_test.c $(HOST_CAN_CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -DRD_BUS_CAN -I$(FW)/tests -o $@ $< $(HOST_CAN_CORE_LIB)

.PHONY: canopen-test
canopen-test: $(CO_TEST_BIN)/canopen_test
	@$(CO_TEST_BIN)/canopen_test

test: canopen-test
