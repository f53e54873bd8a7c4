# tests/canopen_tests.mk - the CANopen node of the CAN variant (host build with RD_BUS_CAN).
#   canopen_test         NMT, heartbeat, EMCY, SDO (exact abort codes, malformed frames), LSS
#                        (fastscan of several nodes), credentials objects
#   fuzz_canopen_frame   libFuzzer: arbitrary frames and timing into rd_co (ASan/UBSan); its smoke
#                        run is part of `test`, `fuzz` runs it for FUZZ_SECONDS
CO_TEST_BIN := $(BUILD)/host/tests
CO_FUZZ_SRCS = $(filter-out $(CAN_MODBUS_ONLY) $(CORE_DIR)/app.c,$(CORE_SRCS))

$(CO_TEST_BIN)/canopen_test: $(FW)/tests/canopen_test.c $(HOST_CAN_CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -DRD_BUS_CAN -I$(FW)/tests -o $@ $< $(HOST_CAN_CORE_LIB)

.PHONY: canopen-test
canopen-test: $(CO_TEST_BIN)/canopen_test
	@$(CO_TEST_BIN)/canopen_test

$(FUZZ_BIN)/fuzz_canopen_frame: $(FW)/tests/fuzz_canopen_frame.c $(CO_FUZZ_SRCS) $(CORE_HDRS) $(CORE_DIR)/gen/canopen_od.h
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_FLAGS) -DRD_BUS_CAN -o $@ $< $(CO_FUZZ_SRCS)

.PHONY: canopen-fuzz-smoke canopen-fuzz
canopen-fuzz-smoke: $(FUZZ_BIN)/fuzz_canopen_frame
	@mkdir -p $(FUZZ_BIN)/corpus-fuzz_canopen_frame
	@$< -max_total_time=$(FUZZ_SMOKE_SECONDS) -max_len=600 -print_final_stats=0 \
	    $(FUZZ_BIN)/corpus-fuzz_canopen_frame >$(FUZZ_BIN)/fuzz_canopen_frame-smoke.log 2>&1 \
	    || { tail -40 $(FUZZ_BIN)/fuzz_canopen_frame-smoke.log; exit 1; }
	@echo "fuzz_canopen_frame: $(FUZZ_SMOKE_SECONDS) s, no findings ($$(grep -o 'Done [0-9]* runs' $(FUZZ_BIN)/fuzz_canopen_frame-smoke.log))"

canopen-fuzz: $(FUZZ_BIN)/fuzz_canopen_frame
	@mkdir -p $(FUZZ_BIN)/corpus-fuzz_canopen_frame
	@$< -max_total_time=$(FUZZ_SECONDS) -max_len=600 $(FUZZ_BIN)/corpus-fuzz_canopen_frame

test: canopen-test canopen-fuzz-smoke
fuzz: canopen-fuzz
fuzz-smoke: canopen-fuzz-smoke
