# ATmega328P build of the beacon -> $(BUILD)/avr/beacon.elf, beacon.hex (+ beacon-faults.elf, the
# test build whose main loop the simulator can hang). Prints flash/RAM use and the worst-case stack
# depth; fails when the application does not fit below its image trailer and the boot section
# (board.yaml: flash - bootloader - trailer).
AVR_DIR    := $(FW)/port/avr
AVR_OUT    := $(BUILD)/avr
AVR_CC     := avr-gcc
AVR_OBJCOPY:= avr-objcopy
AVR_PY     := $(firstword $(wildcard $(ROOT)/.venv/bin/python) python3)
AVR_MCU    := atmega328p
# The real core once it exists, else the stand-in in port/avr/stub (same prototypes).
ifneq ($(wildcard $(FW)/core/app.h),)
AVR_CORE_SRCS := $(filter-out %/host_%.c,$(CORE_SRCS))
AVR_CORE_INC  :=
AVR_CORE_DEF  :=
else
AVR_CORE_SRCS := $(AVR_DIR)/stub/app_stub.c
AVR_CORE_INC  := -I$(AVR_DIR)/stub
AVR_CORE_DEF  := -DRD_STUB_CORE
endif
AVR_SRCS   := $(AVR_DIR)/main.c $(AVR_DIR)/edge_arm.c $(AVR_DIR)/simnote.c $(AVR_CORE_SRCS)
# Port limits checked by `apply` (program.h), from board.yaml `port_limits` through the generated
# board.h (read when a recipe runs, after board.h is regenerated).
board_value = $(shell sed -n 's/^\#define $(1) \([0-9]*\)U*L*$$/\1/p' $(FW)/port/gen/board.h)
AVR_LIMITS  = -DRD_MIN_HF_TICKS=$(call board_value,RD_BOARD_MIN_HF_TICKS)u \
              -DRD_MIN_CHIP_TICKS=$(call board_value,RD_BOARD_MIN_CHIP_TICKS)u
AVR_CFLAGS  = -mmcu=$(AVR_MCU) -DF_CPU=$(call board_value,RD_BOARD_CLOCK_HZ)UL $(AVR_LIMITS) -std=c99 -Os -g -Wall -Wextra \
              -ffunction-sections -fdata-sections -fstack-usage $(AVR_CORE_DEF) \
              $(AVR_CORE_INC) -I$(FW)/core -I$(FW)/core/gen -I$(FW)/port/gen -I$(AVR_DIR) -I$(FW)/boot
AVR_LDFLAGS:= -mmcu=$(AVR_MCU) -Wl,--gc-sections
AVR_FLASH_LIMIT = $(call board_value,RD_BOARD_APP_FLASH_LIMIT)
AVR_RAM_BYTES   = $(call board_value,RD_BOARD_RAM_BYTES)

avr_objs = $(patsubst $(FW)/%.c,$(AVR_OUT)/$(1)/%.o,$(AVR_SRCS)) $(AVR_OUT)/$(1)/early_init.o
AVR_OBJS        := $(call avr_objs,app)
AVR_FAULT_OBJS  := $(call avr_objs,faults)

.PHONY: avr avr-report
all: $(AVR_OUT)/beacon.hex $(AVR_OUT)/beacon-faults.elf avr-report
avr: all

$(FW)/port/gen/board.h: $(ROOT)/hardware/board.yaml $(ROOT)/host/src/ringdot/codegen/board.py
	cd $(ROOT) && $(AVR_PY) -m ringdot.codegen >/dev/null

$(AVR_OUT)/app/%.o: $(FW)/%.c $(FW)/port/gen/board.h $(wildcard $(FW)/core/*.h $(FW)/core/gen/*.h $(AVR_DIR)/*.h)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CFLAGS) -c $< -o $@

$(AVR_OUT)/faults/%.o: $(FW)/%.c $(FW)/port/gen/board.h $(wildcard $(FW)/core/*.h $(FW)/core/gen/*.h $(AVR_DIR)/*.h)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CFLAGS) -DRD_FAULT_INJECTION -c $< -o $@

$(AVR_OUT)/%/early_init.o: $(AVR_DIR)/early_init.S
	@mkdir -p $(dir $@)
	$(AVR_CC) -mmcu=$(AVR_MCU) -c $< -o $@

$(AVR_OUT)/beacon.elf: $(AVR_OBJS)
	$(AVR_CC) $(AVR_LDFLAGS) -o $@ $^

$(AVR_OUT)/beacon-faults.elf: $(AVR_FAULT_OBJS)
	$(AVR_CC) $(AVR_LDFLAGS) -o $@ $^

# beacon.hex carries the image trailer (CRC, version, variant) the bootloader checks before it
# starts the application (firmware/boot/image_trailer.h).
$(AVR_OUT)/beacon.hex: $(AVR_OUT)/beacon.elf $(ROOT)/host/src/ringdot/device/app_image.py
	$(AVR_OBJCOPY) -O ihex -R .eeprom -R .fuse -R .lock -R .signature $< $@.raw
	cd $(ROOT) && $(AVR_PY) -m ringdot.device.app_image $@.raw $@ && rm -f $@.raw

avr-report: $(AVR_OUT)/beacon.elf
	@$(AVR_PY) $(FW)/tools/stack_depth.py --elf $< --su-dir $(AVR_OUT)/app \
	    --flash-limit $(AVR_FLASH_LIMIT) --ram $(AVR_RAM_BYTES)
