# simavr harness that runs the real AVR ELF -> $(BUILD)/sim/beacon-avrsim (files: avrsim.h)
SIM_DIR    := $(FW)/sim
SIM_OUT    := $(BUILD)/sim
SIM_SRCS   := $(SIM_DIR)/avrsim_main.c $(SIM_DIR)/avrsim_pins.c $(SIM_DIR)/avrsim_hooks.c \
              $(SIM_DIR)/avrsim_uart.c $(SIM_DIR)/avrsim_eeprom.c $(SIM_DIR)/avrsim_hex.c \
              $(SIM_DIR)/avrsim_flash.c $(SIM_DIR)/avrsim_bus.c $(SIM_DIR)/avrsim_can.c \
              $(HARNESS_SRCS) $(HARNESS_DIR)/slcan.c
SIM_CFLAGS := -std=gnu99 -O2 -g -Wall -Wextra -Werror $(shell pkg-config --cflags simavr) \
              -I$(SIM_DIR) -I$(HARNESS_DIR) -I$(FW)/port/gen -I$(FW)/port/avr -I$(FW)/core \
              -DBEACON_DEFAULT_ELF='"$(BUILD)/avr/beacon.elf"' \
              -DBEACON_CAN_DEFAULT_ELF='"$(BUILD)/avr/beacon-can.elf"'
SIM_LIBS   := $(shell pkg-config --libs simavr) -lelf

all: $(SIM_OUT)/beacon-avrsim

$(SIM_OUT)/beacon-avrsim: $(SIM_SRCS) $(wildcard $(SIM_DIR)/*.h) $(HARNESS_HDRS) $(FW)/port/gen/board.h \
                          $(FW)/port/avr/mcp2515_regs.h
	@mkdir -p $(dir $@)
	$(CC) $(SIM_CFLAGS) -o $@ $(SIM_SRCS) $(SIM_LIBS)

# optiboot for the simulated flashing path, built from the source Debian's arduino-core-avr
# installs. Debian's prebuilt optiboot_atmega328.hex is 532 bytes (avr-gcc 5.4): its last 20 bytes
# lie past the end of the 32 KB flash, so it cannot work in the 512-byte boot section. Without the
# start-up LED flashes the same source is 496 bytes and fits. (Same UART, baud rate and protocol.)
OPTIBOOT_SRC := /usr/share/arduino/hardware/arduino/avr/bootloaders/optiboot
all: $(SIM_OUT)/optiboot_atmega328.hex

$(SIM_OUT)/optiboot_atmega328.elf: $(OPTIBOOT_SRC)/optiboot.c
	@mkdir -p $(dir $@)
	avr-gcc -g -Os -fno-inline-small-functions -fno-split-wide-types -mrelax -mmcu=atmega328p \
	    -DF_CPU=16000000L -DBAUD_RATE=115200 -DLED_START_FLASHES=0 -I$(OPTIBOOT_SRC) \
	    -Wl,--section-start=.text=0x7e00 -Wl,--section-start=.version=0x7ffe -Wl,--relax \
	    -nostartfiles -nostdlib -o $@ $< 2>/dev/null

# Without the optiboot source (Debian arduino-core-avr) the rest still builds; the flashing tests
# then report the missing hex.
ifeq ($(wildcard $(OPTIBOOT_SRC)/optiboot.c),)
$(SIM_OUT)/optiboot_atmega328.hex:
	@echo "sim: warning: $(OPTIBOOT_SRC)/optiboot.c not found (install arduino-core-avr)" >&2
endif

ifneq ($(wildcard $(OPTIBOOT_SRC)/optiboot.c),)
$(SIM_OUT)/optiboot_atmega328.hex: $(SIM_OUT)/optiboot_atmega328.elf
	avr-objcopy -O ihex -j .text -j .version $< $@.tmp && mv $@.tmp $@
	@size=$$(avr-size -A $< | awk '$$1==".text"{print $$2}'); \
	  if [ "$$size" -gt 510 ]; then echo "sim: optiboot is $$size bytes, > 510" >&2; rm -f $@; exit 1; fi
endif
