# The boot-section bootloader (firmware/boot) -> $(BUILD)/boot/bootloader.elf, bootloader.hex.
# No C run-time (-nostartfiles): main sits at the start of the boot section and the bootloader
# owns no .data/.bss, so the handover block at RAMSTART survives until it is read. Fails when it
# does not fit the boot section (board.yaml mcu.bootloader_bytes); prints its size.
BOOT_DIR   := $(FW)/boot
BOOT_OUT   := $(BUILD)/boot
BOOT_CFLAGS = -mmcu=atmega328p -DF_CPU=$(call board_value,RD_BOARD_CLOCK_HZ)UL -std=gnu99 -Os -g \
              -Wall -Wextra -Werror -fno-inline-small-functions -fno-split-wide-types -fno-jump-tables -mrelax \
              -I$(BOOT_DIR) -I$(FW)/port/gen
BOOT_LDFLAGS = -nostartfiles -nostdlib -Wl,--relax \
               -Wl,--section-start=.text=$(call board_value_hex,RD_BOARD_BOOT_START)
board_value_hex = $(shell sed -n 's/^\#define $(1) \(0x[0-9A-Fa-f]*\)U*L*$$/\1/p' $(FW)/port/gen/board.h)

.PHONY: boot-report
all: $(BOOT_OUT)/bootloader.hex boot-report

$(BOOT_OUT)/bootloader.elf: $(BOOT_DIR)/bootloader.c $(wildcard $(BOOT_DIR)/*.h) $(FW)/port/gen/board.h
	@mkdir -p $(dir $@)
	avr-gcc $(BOOT_CFLAGS) $(BOOT_LDFLAGS) -o $@ $<
	@if avr-size -A $@ | awk '($$1==".data"||$$1==".bss")&&$$2>0{bad=1}END{exit !bad}'; then \
	  echo "boot: the bootloader must not use .data/.bss (they overlay the handover block)" >&2; \
	  rm -f $@; exit 1; fi

$(BOOT_OUT)/bootloader.hex: $(BOOT_OUT)/bootloader.elf
	avr-objcopy -O ihex -j .text $< $@.tmp && mv $@.tmp $@

boot-report: $(BOOT_OUT)/bootloader.elf
	@size=$$(avr-size -A $< | awk '$$1==".text"{print $$2}'); \
	  limit=$(call board_value,RD_BOARD_BOOTLOADER_BYTES); \
	  echo "boot: bootloader $$size of $$limit bytes (boot section at $(call board_value_hex,RD_BOARD_BOOT_START))"; \
	  if [ "$$size" -gt "$$limit" ]; then echo "boot: the bootloader does not fit the boot section" >&2; exit 1; fi
