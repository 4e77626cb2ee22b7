VENV ?= .venv
PYTHON ?= python3

.PHONY: install system-deps run validate presag test test-all bench fmus clean accept-reference mutants

install: $(VENV)/.installed

# Re-install whenever the dependencies or the package list change.
$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --upgrade pip
	$(VENV)/bin/python -m pip install -e '.[test]'
	touch $@

run: fmus
	$(VENV)/bin/pantocat run scenarios/multidomain_160kmh.ssd --out out/multidomain_160kmh --overwrite

validate: $(VENV)/.installed
	$(VENV)/bin/pantocat validate en50318 --out out/en50318 --overwrite --json out/en50318/report.json

presag: $(VENV)/.installed
	mkdir -p out
	$(VENV)/bin/pantocat catenary presag --json out/presag.json

# Debian's libtbb12: the runtime of Ecos (ecospy), one of the third-party importers the tests run.
# Debian's chromium: the browser the report test renders `pantocat report` pages in (headless).
system-deps:
	@{ ldconfig -p | grep -q 'libtbb\.so\.12' && command -v chromium >/dev/null; } \
		|| { apt-get update -qq && apt-get install -y -qq libtbb12 chromium; } \
		|| { echo "error: the tests need Debian's libtbb12 (Ecos import) and chromium (report rendering): apt-get install libtbb12 chromium"; exit 1; }

test: $(VENV)/.installed system-deps
	$(VENV)/bin/python -m pytest -q -m "not slow"

test-all: $(VENV)/.installed system-deps
	$(VENV)/bin/python -m pytest -q

bench: $(VENV)/.installed fmus
	$(VENV)/bin/python benchmarks/run.py

# FMI 2.0 co-simulation FMUs (pythonfmu), validated with fmpy: fmus/Catenary.fmu, fmus/Pantograph.fmu,
# fmus/PantographVehicle.fmu, fmus/Aerodynamics.fmu, fmus/Electromagnetics.fmu; and fmus/*.ssp
fmus: $(VENV)/.installed
	$(VENV)/bin/python -m pantocat.fmubuild --out fmus

# Review and accept a deliberate change of the committed EN 50318 results (tests/reference/en50318.json):
# runs every case, prints each statistic that moved, rewrites the file (then: git diff tests/reference).
accept-reference: $(VENV)/.installed fmus
	$(VENV)/bin/python tests/reference/accept.py

# Mutation testing (mutmut, extra `mutation`) of the modules and with the fast tests listed in
# pyproject.toml [tool.mutmut]; MUTANTS='catenary_fmu.structure*' restricts it to some mutants.
# Prints every surviving mutant (README, "Testing").
MUTANTS ?=
mutants: $(VENV)/.mutation
	$(VENV)/bin/mutmut run $(MUTANTS)
	$(VENV)/bin/mutmut results

$(VENV)/.mutation: $(VENV)/.installed
	$(VENV)/bin/python -m pip install -e '.[test,mutation]'
	touch $@

clean:
	rm -rf out build fmus mutants .pytest_cache src/*.egg-info
	find src tests -name __pycache__ -type d -prune -exec rm -rf {} +
