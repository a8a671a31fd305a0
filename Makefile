# HUSP — the two commands are `make demo` and `make test`; everything else is a step of them.
# Each target installs what it needs (Debian packages, the .venv, npm packages) on first use.

SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
BUILD := build/firmware
ARMBUILD := build-arm
JOBS  ?= $(shell nproc)
HAVE_WEB := $(wildcard web/package.json)

.PHONY: all setup deps venv firmware arm web web-deps lint test test-c test-arm test-py test-web demo clean help

all: setup

help:
	@echo "make demo   start the HUSP demo (virtual probe, bundled cases)"
	@echo "make test   lint, type-check and run every test (C, ARM under qemu, Python, browser)"
	@echo "make arm    cross-build the firmware for ARMv5TE soft-float into $(ARMBUILD)/"

setup: deps venv firmware web

deps:
	@scripts/install-deps

venv: $(VENV)/.installed
$(VENV)/.installed: pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

firmware:
	cmake -S firmware -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
	cmake --build $(BUILD) -j $(JOBS)

arm: deps
	cmake -S firmware -B $(ARMBUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release \
	      -DCMAKE_TOOLCHAIN_FILE=$(CURDIR)/firmware/cmake/arm-linux-gnueabi.cmake
	cmake --build $(ARMBUILD) -j $(JOBS)

web-deps:
ifneq ($(HAVE_WEB),)
	cd web && { [ -d node_modules ] && [ node_modules/.package-lock.json -nt package-lock.json ] || npm ci --no-audit --no-fund; }
endif

web: web-deps
ifneq ($(HAVE_WEB),)
	cd web && npm run build
endif

lint: venv web-deps
	$(VENV)/bin/ruff check husp tests bench
	$(VENV)/bin/ruff format --check husp tests bench
ifneq ($(HAVE_WEB),)
	cd web && npm run typecheck && npm run lint && npm run format:check
endif

test-c: firmware
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

test-arm: arm
	ctest --test-dir $(ARMBUILD) --output-on-failure -j $(JOBS)

test-py: venv firmware
	$(VENV)/bin/pytest -q tests

test-web: setup
ifneq ($(HAVE_WEB),)
	cd web && npm test
endif

test: setup lint test-c test-arm test-py test-web
	@echo "make test: all suites passed"

demo: setup
	$(VENV)/bin/husp demo

clean:
	rm -rf build $(ARMBUILD) out
