# simavr harness that runs the real AVR ELF -> $(BUILD)/sim/beacon-avrsim
SIM_DIR    := $(FW)/sim
SIM_OUT    := $(BUILD)/sim
SIM_CFLAGS := -std=gnu99 -O2 -g -Wall -Wextra $(shell pkg-config --cflags simavr) \
              -I$(FW)/port/gen -DBEACON_DEFAULT_ELF='"$(BUILD)/avr/beacon.elf"'
SIM_LIBS   := $(shell pkg-config --libs simavr) -lelf

all: $(SIM_OUT)/beacon-avrsim

$(SIM_OUT)/beacon-avrsim: $(SIM_DIR)/beacon_avrsim.c $(FW)/port/gen/board.h
	@mkdir -p $(dir $@)
	$(CC) $(SIM_CFLAGS) -o $@ $< $(SIM_LIBS)
