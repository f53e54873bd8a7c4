# tests/modbus_tests.mk - commissioning tests (Modbus RTU server, registers, config store).
#   modbus_rtu_test           framing/timing, exceptions, lock/staging, commands, diagnostics, random frames
#   modbus_config_store_test  A/B store rules and exhaustive power cuts
#   modbus_security_test      SipHash, FC 65 serial operations, unlock lockout, save rate, wear
#   fuzz_modbus_frame         libFuzzer: bytes + timing into rd_comm (ASan/UBSan)
#   fuzz_config_load          libFuzzer: arbitrary EEPROM content into rd_store_load (ASan/UBSan)
# `test` runs the unit tests and fuzz-smoke (30 s in total); `fuzz` runs each target for FUZZ_SECONDS.
MB_TEST_BIN  := $(BUILD)/host/tests
MB_TESTS     := modbus_rtu_test modbus_config_store_test modbus_security_test
MB_TEST_HDRS := $(FW)/tests/modbus_test.h
MB_SRCS      := $(addprefix $(FW)/core/,crc16.c modbus_rtu.c config_store.c regs.c commission.c \
                  program.c encoder.c siphash.c nv_counter.c credentials.c serial_ops.c) \
                $(FW)/core/gen/registers.c
FUZZ_TARGETS := fuzz_modbus_frame fuzz_config_load
FUZZ_CC      ?= clang
FUZZ_FLAGS   := -std=c99 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
                -I$(FW)/core -I$(FW)/core/gen -I$(FW)/tests
FUZZ_SECONDS ?= 300
FUZZ_SMOKE_SECONDS ?= 15

$(addprefix $(MB_TEST_BIN)/,$(MB_TESTS)): $(MB_TEST_BIN)/%: $(FW)/tests/%.c $(MB_TEST_HDRS) $(HOST_CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -I$(FW)/tests -o $@ $< $(HOST_CORE_LIB)

$(addprefix $(FUZZ_BIN)/,$(FUZZ_TARGETS)): $(FUZZ_BIN)/%: $(FW)/tests/%.c $(MB_SRCS) $(MB_TEST_HDRS) $(CORE_HDRS) $(CORE_DIR)/gen/registers.h
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_FLAGS) -o $@ $< $(MB_SRCS)

.PHONY: modbus-test modbus-fuzz-smoke modbus-fuzz
modbus-test: $(addprefix $(MB_TEST_BIN)/,$(MB_TESTS))
	@$(MB_TEST_BIN)/modbus_rtu_test
	@$(MB_TEST_BIN)/modbus_config_store_test
	@$(MB_TEST_BIN)/modbus_security_test

# Each run starts from an empty corpus directory under build/ (kept between `make fuzz` runs).
modbus-fuzz-smoke: $(addprefix $(FUZZ_BIN)/,$(FUZZ_TARGETS))
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_BIN)/corpus-$$t && \
	  $(FUZZ_BIN)/$$t -max_total_time=$(FUZZ_SMOKE_SECONDS) -max_len=600 -print_final_stats=0 \
	    $(FUZZ_BIN)/corpus-$$t >$(FUZZ_BIN)/$$t-smoke.log 2>&1 \
	    || { tail -40 $(FUZZ_BIN)/$$t-smoke.log; exit 1; }; \
	  echo "$$t: $(FUZZ_SMOKE_SECONDS) s, no findings ($$(grep -o 'Done [0-9]* runs' $(FUZZ_BIN)/$$t-smoke.log))"; \
	done

modbus-fuzz: $(addprefix $(FUZZ_BIN)/,$(FUZZ_TARGETS))
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_BIN)/corpus-$$t && \
	  $(FUZZ_BIN)/$$t -max_total_time=$(FUZZ_SECONDS) -max_len=600 $(FUZZ_BIN)/corpus-$$t || exit 1; \
	done

test: modbus-test modbus-fuzz-smoke
fuzz: modbus-fuzz
fuzz-smoke: modbus-fuzz-smoke
