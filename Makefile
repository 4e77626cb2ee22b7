VENV ?= .venv
PYTHON ?= python3

.PHONY: install run validate presag test test-all bench fmus clean

install: $(VENV)/.installed

# Re-install whenever the dependencies or the package list change.
$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --upgrade pip
	$(VENV)/bin/python -m pip install -e '.[test]'
	touch $@

run: fmus
	$(VENV)/bin/pantocat run scenarios/en50318_250kmh.ssd --out out/en50318_250kmh --overwrite

validate: $(VENV)/.installed
	$(VENV)/bin/pantocat validate en50318 --out out/en50318 --overwrite --json out/en50318/report.json

presag: $(VENV)/.installed
	mkdir -p out
	$(VENV)/bin/pantocat catenary presag --json out/presag.json

test: $(VENV)/.installed
	$(VENV)/bin/python -m pytest -q -m "not slow"

test-all: $(VENV)/.installed
	$(VENV)/bin/python -m pytest -q

bench: $(VENV)/.installed fmus
	$(VENV)/bin/python benchmarks/run.py

# FMI 2.0 co-simulation FMUs (pythonfmu), validated with fmpy: fmus/Catenary.fmu, fmus/Pantograph.fmu
fmus: $(VENV)/.installed
	$(VENV)/bin/python -m pantocat.fmubuild --out fmus

clean:
	rm -rf out build fmus .pytest_cache src/*.egg-info
	find src tests -name __pycache__ -type d -prune -exec rm -rf {} +
