# core/core.mk - the portable firmware core (C99, no MCU headers).
#   CORE_SRCS        every core source (ports compile these with their own compiler)
#   CORE_INC         include flags for the core and its generated headers
#   HOST_CORE_LIB    the core built for the host (tests, beacon-sim)
#   HOST_EDGE_LIB    encoder + program + edge generator only (no commissioning)
CORE_DIR  := $(FW)/core
CORE_SRCS := $(sort $(wildcard $(CORE_DIR)/*.c $(CORE_DIR)/gen/*.c))
CORE_HDRS := $(wildcard $(CORE_DIR)/*.h $(CORE_DIR)/gen/*.h)
CORE_INC  := -I$(CORE_DIR) -I$(CORE_DIR)/gen
CORE_EDGE_SRCS := $(CORE_DIR)/encoder.c $(CORE_DIR)/program.c $(CORE_DIR)/edgegen.c
PYTHON    ?= $(ROOT)/.venv/bin/python

HOST_CORE_OBJS := $(patsubst $(CORE_DIR)/%.c,$(BUILD)/host/core/%.o,$(CORE_SRCS))
HOST_EDGE_OBJS := $(patsubst $(CORE_DIR)/%.c,$(BUILD)/host/core/%.o,$(CORE_EDGE_SRCS))
HOST_CORE_LIB  := $(BUILD)/host/libringdot_core.a
HOST_EDGE_LIB  := $(BUILD)/host/libringdot_edge.a

# Generated register header (single source: protocol/registers.yaml, generator ringdot.codegen).
$(CORE_DIR)/gen/registers.h: $(ROOT)/protocol/registers.yaml
	cd $(ROOT) && $(PYTHON) -m ringdot.codegen >/dev/null && touch $@

$(BUILD)/host/core/%.o: $(CORE_DIR)/%.c $(CORE_HDRS) $(CORE_DIR)/gen/registers.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -c -o $@ $<

$(HOST_CORE_LIB): $(HOST_CORE_OBJS)
	@rm -f $@
	ar rcs $@ $^

$(HOST_EDGE_LIB): $(HOST_EDGE_OBJS)
	@rm -f $@
	ar rcs $@ $^
