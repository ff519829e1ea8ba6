# The two commands a newcomer needs:  `make run`  and  `make test`.
# Both create the virtual environment .venv on first use and reinstall when
# pyproject.toml changes, so nothing else has to be set up by hand.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test lint install

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	mkdir -p var
	$(BIN)/chamberlab demo-recording var/demo-recording.csv
	$(BIN)/chamberlab analyze var/demo-recording.csv --circumference-mm 565.5 --r0-mm 60

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

test: lint
	$(BIN)/python -m pytest
