# ringdot firmware build. Each part keeps its rules in its own fragment:
#   core/core.mk        portable core sources (CORE_SRCS) and generated headers
#   harness/harness.mk  what both simulators share (trace writer, pty, EEPROM file, options)
#   port/host/host.mk   native build -> build/host/beacon-sim
#   port/avr/avr.mk     ATmega328P build -> build/avr/beacon.elf, beacon.hex (size + stack report)
#   boot/boot.mk        boot-section bootloader -> build/boot/bootloader.hex (size report)
#   sim/sim.mk          simavr harness -> build/sim/beacon-avrsim
#   tests/tests.mk      C unit tests (host build), fuzz targets
# Targets: all (everything buildable), test (C unit tests), fuzz (long fuzz runs), fuzz-smoke, clean.
FW       := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
ROOT     := $(abspath $(FW)/..)
BUILD    := $(FW)/build
# fuzz binaries, corpora and smoke logs (used in rule targets, so defined before the fragments)
FUZZ_BIN := $(BUILD)/fuzz
CC       ?= cc
CFLAGS_HOST := -std=c99 -O2 -g -Wall -Wextra -Werror -pedantic -I$(FW)/core -I$(FW)/core/gen

.PHONY: all test fuzz fuzz-smoke clean
all:
test:
fuzz:
fuzz-smoke:

-include $(wildcard $(FW)/core/*.mk $(FW)/harness/*.mk $(FW)/port/host/*.mk $(FW)/port/avr/*.mk $(FW)/boot/*.mk $(FW)/sim/*.mk $(FW)/tests/*.mk)

clean:
	rm -rf $(BUILD)
