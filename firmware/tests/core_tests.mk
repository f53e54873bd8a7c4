# tests/core_tests.mk - C unit tests of the firmware core, host build (`make -C firmware test`).
#   core_edgegen   generator vs. a literal SPEC §4 reference, 10^6-symbol runs, restarts
#   core_program   encoder symbol strings and validator cases
#   core_app       the application: packet-boundary program switches, identify, commissioning
#   core_vectors   every protocol/vectors/*.vec: symbols and edge ticks identical
CORE_TEST_BIN := $(BUILD)/host/tests
CORE_TEST_HDRS := $(wildcard $(FW)/tests/core_*.h)
CORE_EDGE_TESTS := core_edgegen core_program core_vectors
CORE_APP_TESTS := core_app

$(addprefix $(CORE_TEST_BIN)/,$(CORE_EDGE_TESTS)): $(CORE_TEST_BIN)/%: $(FW)/tests/%.c $(CORE_TEST_HDRS) $(HOST_EDGE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -I$(FW)/tests -o $@ $< $(HOST_EDGE_LIB)

$(addprefix $(CORE_TEST_BIN)/,$(CORE_APP_TESTS)): $(CORE_TEST_BIN)/%: $(FW)/tests/%.c $(CORE_TEST_HDRS) $(HOST_CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -I$(FW)/tests -o $@ $< $(HOST_CORE_LIB)

.PHONY: core-test
core-test: $(addprefix $(CORE_TEST_BIN)/,$(CORE_EDGE_TESTS) $(CORE_APP_TESTS))
	@$(CORE_TEST_BIN)/core_edgegen
	@$(CORE_TEST_BIN)/core_program
	@$(CORE_TEST_BIN)/core_app
	@$(CORE_TEST_BIN)/core_vectors $(ROOT)/protocol/vectors

test: core-test
