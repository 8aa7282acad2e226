# The two commands: `make demo` runs the default inspection mission, `make test` runs the checks.
# Both create .venv on first use and install what is needed (Python packages, Graphviz for the
# tree diagram, NuSMV 2.5.4 built from source for the second model checker).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
NUSMV := $(VENV)/nusmv/bin/NuSMV
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: demo test test-all lint typecheck pytest clean system

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

system:
	@command -v dot >/dev/null || { $(SUDO) apt-get update -q && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q graphviz; }
	@command -v chromium >/dev/null || { $(SUDO) apt-get update -q && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q chromium; }

$(NUSMV): | $(STAMP)
	bash scripts/build_nusmv.sh $(VENV)

demo: $(STAMP) system
	$(BIN)/pipeinspect run scenarios/default.yaml --seed 1 --out runs/default

lint: $(STAMP)
	$(BIN)/ruff check pipeinspect tests bench scripts examples
	$(BIN)/lint-imports

typecheck: $(STAMP)
	$(BIN)/mypy pipeinspect

# Locally the tests marked slow are left out; CI (CI=true) and `make test-all` run the whole suite.
# The tests run on JOBS processes (pytest-xdist), except those paced by the wall clock (marked
# realtime): they run after the others, alone, so that no test shares the machine with itself.
JOBS ?= 2
NOT_SLOW := $(if $(CI),, and not slow)

pytest: $(STAMP) system $(NUSMV)
	$(BIN)/pytest -q -n $(JOBS) -m "not realtime$(NOT_SLOW)"
	$(BIN)/pytest -q -m "realtime$(NOT_SLOW)"

test-all: lint typecheck
	$(MAKE) pytest CI=true

test: lint typecheck pytest

clean:
	rm -rf $(VENV) runs
