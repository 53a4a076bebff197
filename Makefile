# Stability margins from piloted 3-2-1-1 inputs.  `make reports FLIGHT=8`, `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DATA   ?= data
OUT    ?= reports
FLIGHT ?= 8
SEED   ?= 0

.PHONY: setup data reports campaign test bench clean check-pango

setup: $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "Python >= 3.11 is needed (found " + sys.version.split()[0] + ")")'
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

# WeasyPrint needs Pango from the system; say what to install instead of a stack trace.
check-pango: $(STAMP)
	@$(PY) -m pipeline.pdf --check || { \
	  echo "PDF output needs the Pango library: on Debian/Ubuntu 'apt-get install libpango-1.0-0 libpangoft2-1.0-0'"; \
	  echo "(on macOS: brew install pango), then run make again."; exit 1; }

# The synthetic campaign is (re)made only in the default data/ directory, and again
# whenever the simulator or its configuration changes; DATA=/your/logs is never written to.
SIM_DEPS := pipeline/simulate.py configs/campaign/default.toml configs/aircraft/lca-like.toml
data/.campaign: $(STAMP) $(SIM_DEPS)
	$(VENV)/bin/margins simulate --out data --seed $(SEED)
	@touch $@

data: data/.campaign

LOGS := $(if $(filter data data/,$(DATA)),data/.campaign)

reports: $(LOGS) check-pango
	$(VENV)/bin/margins run --flight $(FLIGHT) --data $(DATA) --out $(OUT)

campaign: $(LOGS) check-pango
	$(VENV)/bin/margins campaign --data $(DATA) --out $(OUT)



test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m benchmarks

clean:
	rm -rf $(VENV) $(DATA) $(OUT) benchmarks/results build *.egg-info
