# eme-cosim developer entry points. Each target creates .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Debian packages the tests need (C toolchain for the native FMU, valgrind for its memory check,
# chromium for the report rendering check) are installed by `system-deps` where missing and
# apt-get is usable; elsewhere the tests that need them skip with a message.

.PHONY: demo test test-fast venv system-deps clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

system-deps:
	@missing=""; \
	command -v cc >/dev/null 2>&1 || missing="$$missing gcc"; \
	command -v valgrind >/dev/null 2>&1 || missing="$$missing valgrind"; \
	command -v chromium >/dev/null 2>&1 || missing="$$missing chromium"; \
	if [ -n "$$missing" ]; then \
	  if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	    echo "installing system packages:$$missing"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null) \
	      || echo "warning: could not install$$missing; tests that need them will skip"; \
	  else echo "warning: missing system packages:$$missing (tests that need them will skip)"; fi; \
	fi

demo: $(STAMP)
	$(BIN)/eme-cosim demo --out reports/demo

test: $(STAMP) system-deps
	$(BIN)/python -m pytest -n 2 --timeout 900

test-fast: $(STAMP)
	$(BIN)/python -m pytest -n 2 -m "not slow" --timeout 300

clean:
	rm -rf $(VENV) reports build dist *.egg-info
