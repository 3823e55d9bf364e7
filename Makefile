# Quick start: `make demo` then `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/spall simulate --width-mm 2 --snr-db 10 --slip 0.01 --seed 0 --out reports/demo/rig_2mm.csv --plot --force
	$(BIN)/spall diagnose reports/demo/rig_2mm.csv --out reports/demo/diagnosis --force
	$(BIN)/spall report --quick --out reports/latest
	@echo "demo record and its diagnosis in reports/demo/; comparison report in reports/latest/report.html"

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python bench/bench_simulator.py
	$(BIN)/python bench/bench_diagnostics.py
	$(BIN)/python bench/bench_generate.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
