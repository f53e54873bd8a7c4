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

# `make -C firmware core-cycles`: CPU cycles of rd_eg_next() on the ATmega328P, measured in simavr
# (a figure, not a test; needs avr-gcc and libsimavr).
CORE_CYC_ELF := $(BUILD)/avr/core_cycles_avr.elf
CORE_CYC_SIM := $(BUILD)/host/tests/core_cycles_sim
$(CORE_CYC_ELF): $(FW)/tests/core_cycles_avr.c $(CORE_EDGE_SRCS) $(CORE_HDRS)
	@mkdir -p $(dir $@)
	avr-gcc -mmcu=atmega328p -DF_CPU=16000000UL -std=c99 -Os -Wall -Wextra $(CORE_INC) -o $@ $< $(CORE_EDGE_SRCS)
$(CORE_CYC_SIM): $(FW)/tests/core_cycles_sim.c
	@mkdir -p $(dir $@)
	$(CC) -O1 -o $@ $< -lsimavr -lelf
.PHONY: core-cycles
core-cycles: $(CORE_CYC_ELF) $(CORE_CYC_SIM)
	@$(CORE_CYC_SIM) $< $$(avr-nm $< | awk '$$3=="res_done"{print $$1}') \
	    $$(avr-nm $< | awk '$$3=="res_worst"{print $$1}') $$(avr-nm $< | awk '$$3=="res_mean"{print $$1}')
