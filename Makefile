# The two commands a newcomer needs:  `make run`  and  `make test`.
# Both create the virtual environment .venv on first use and reinstall when
# pyproject.toml changes, so nothing else has to be set up by hand.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

CHROMIUM := /usr/bin/chromium

# Where `make run` listens: `make run PORT=8100 HOST=0.0.0.0`.
HOST = 127.0.0.1
PORT = 8000

.PHONY: run test lint install browser

# The first install takes a few minutes; pip prints each package as it comes.
$(STAMP): pyproject.toml
	@echo "Installing chamberlab and its dependencies into $(VENV) (a few minutes the first time)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The embedded default: SQLite under ./var, analyses in-process, the demo clinic
# seeded on first start (its users and passwords are printed), on $(HOST):$(PORT).
run: $(STAMP)
	$(BIN)/chamberlab serve --host $(HOST) --port $(PORT)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/mypy

# The browser tests drive Debian's Chromium (a test tool's own browser download fails
# offline). Installed here when missing; without it they are skipped, and fail under CI.
browser:
	@test -x $(CHROMIUM) \
	  || apt-get install -y -qq chromium >/dev/null 2>&1 \
	  || (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq chromium >/dev/null 2>&1) \
	  || echo "note: could not install Debian's chromium (needs root and apt); browser tests will be skipped"

test: lint browser
	$(BIN)/python -m pytest
