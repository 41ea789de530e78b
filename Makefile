# The two commands of the README: `make demo` (the main job) and `make test` (the tests).
# Both create .venv with pinned dependencies on first use.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

export ROS_AUTOMATIC_DISCOVERY_RANGE ?= OFF

.PHONY: demo test lint bench clean

$(STAMP): requirements.txt constraints.txt setup.py setup.cfg
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/lmpc-walking-demo --out $(OUT)

test: $(STAMP)
	$(BIN)/python -m pytest -q test

lint: $(STAMP)
	$(BIN)/ruff check src test launch

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info src/*.egg-info
