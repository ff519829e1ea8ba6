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

# The embedded default: SQLite under ./var, analyses in-process, the demo clinic
# seeded on first start (its users and passwords are printed), on port 8000.
run: $(STAMP)
	$(BIN)/chamberlab serve --host 127.0.0.1 --port 8000

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

test: lint
	$(BIN)/python -m pytest
