# ringdot — top-level build. `make demo` and `make test` bootstrap everything they need.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
# Debian packages the build and the tests use (installed by `make setup` when running as root).
APT_PACKAGES := gcc-avr avr-libc binutils-avr simavr libsimavr-dev libelf-dev avrdude arduino-core-avr mbpoll \
                clang clang-format libclang-rt-14-dev pkg-config gcc make mosquitto

.PHONY: setup sysdeps venv firmware test test-c test-py check format bench fuzz demo clean

setup: sysdeps venv

sysdeps:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "setup: installing $$missing"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing) >/dev/null || exit 1; \
	  else \
	    echo "setup: missing Debian packages; run: sudo apt-get install $$missing"; exit 1; \
	  fi; \
	fi

venv: $(VENV)/.stamp

$(VENV)/.stamp: host/pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	@$(PY) -m pip install -q --upgrade pip
	@$(PY) -m pip install -q -e 'host[dev]'
	@touch $@

firmware: setup
	@$(MAKE) -s -C firmware all

test: setup
	@$(MAKE) -s -C firmware all test
	@$(VENV)/bin/pytest -q -n 2 --dist loadfile host/tests tests

# generated files (*/gen/*) are laid out by their generators and checked for staleness instead
check: venv
	@$(VENV)/bin/ruff format --check host bench tests
	@$(VENV)/bin/ruff check host bench tests
	@$(PY) -m ringdot.codegen --check
	@find firmware hardware -name '*.[ch]' -not -path '*/build/*' -not -path '*/gen/*' | xargs -r clang-format --dry-run --Werror

format: venv
	@$(VENV)/bin/ruff format host bench tests
	@$(VENV)/bin/ruff check --fix host bench tests
	@find firmware hardware -name '*.[ch]' -not -path '*/build/*' -not -path '*/gen/*' | xargs -r clang-format -i

bench: setup
	@$(MAKE) -s -C firmware all
	@$(PY) bench/run.py

fuzz: setup
	@$(MAKE) -s -C firmware fuzz

demo: setup
	@$(MAKE) -s -C firmware all
	@$(VENV)/bin/ringdot demo --out demo-out $(DEMO_ARGS)

clean:
	@$(MAKE) -s -C firmware clean
	rm -rf demo-out examples-out
