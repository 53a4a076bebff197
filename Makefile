# Stability margins from piloted 3-2-1-1 inputs.  `make reports FLIGHT=8`, `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DATA   ?= data
OUT    ?= reports
FLIGHT ?= 8
SEED   ?= 0
# The repository's configuration, passed explicitly: the installed command never reads the
# current directory on its own (without these it uses its packaged copies, and no overrides).
CONFIGS := --config configs/methods.toml --aircraft-dir configs/aircraft --overrides-dir configs/segments

.PHONY: setup data reports campaign campaign-dask test test-fast test-under-load bench clean check-pango

setup: $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "Python >= 3.11 is needed (found " + sys.version.split()[0] + ")")'
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

# WeasyPrint needs Pango from the system; say what to install instead of a stack trace.
check-pango: $(STAMP)
	@$(PY) -m pipeline.report.pdf --check || { \
	  echo "PDF output needs the Pango library: on Debian/Ubuntu 'apt-get install libpango-1.0-0 libpangoft2-1.0-0'"; \
	  echo "(on macOS: brew install pango), then run make again."; exit 1; }

# The synthetic campaign is (re)made only in the default data/ directory, and again
# whenever the simulator or its configuration changes; DATA=/your/logs is never written to.
SIM_DEPS := $(wildcard pipeline/sim/*.py) pipeline/model/atmosphere.py pipeline/model/loop.py pipeline/io/flightlog.py \
            configs/campaign/default.toml configs/aircraft/lca-like.toml
data/.campaign: $(STAMP) $(SIM_DEPS)
	$(VENV)/bin/margins simulate --out data --seed $(SEED) --campaign configs/campaign/default.toml \
	  --aircraft-dir configs/aircraft
	@touch $@

data: data/.campaign

LOGS := $(if $(filter data data/,$(DATA)),data/.campaign)

reports: $(LOGS) check-pango
	$(VENV)/bin/margins run --flight $(FLIGHT) --data $(DATA) --out $(OUT) $(CONFIGS)

campaign: $(LOGS) check-pango
	$(VENV)/bin/margins campaign --data $(DATA) --out $(OUT) $(CONFIGS)

# one certification evidence pack, EVIDENCE/flight_<NNN>_<hash>.zip (docs/evidence.md); its SHA-256 is
# printed for the test log.  KEY=path/signing.key signs it (make a key pair with: margins keygen --out DIR)
EVIDENCE ?= evidence
KEY      ?=
.PHONY: evidence
evidence: $(LOGS) check-pango
	$(VENV)/bin/margins evidence --flight $(FLIGHT) --data $(DATA) --out $(EVIDENCE) $(CONFIGS) $(if $(KEY),--sign $(KEY))

# the same campaign on a Dask cluster started here for a try: a scheduler and two single-threaded
# workers on this machine, as on a real cluster (README, "A campaign on a Dask cluster").  The cluster is
# shut down through a client (scheduler and workers close in order, no CommClosedError), then waited for;
# its logs go to a temporary directory, removed when all went well, kept (and named) otherwise.
DASK_PORT ?= 8786
DASK_CTL   = $(PY) -c 'import sys; from distributed import Client; c = Client(sys.argv[1], timeout=30); what = sys.argv[2]; \
             c.wait_for_workers(2, timeout=60) if what == "up" else c.retire_workers(list(c.scheduler_info()["workers"]), \
             close_workers=True, remove=True) if what == "retire" else c.shutdown()'
campaign-dask: $(LOGS) check-pango
	@logs=$$(mktemp -d); addr=tcp://127.0.0.1:$(DASK_PORT); \
	$(VENV)/bin/dask scheduler --host 127.0.0.1 --port $(DASK_PORT) --no-dashboard >$$logs/scheduler.log 2>&1 & s=$$!; \
	$(VENV)/bin/dask worker $$addr --nworkers 2 --nthreads 1 --no-dashboard >$$logs/workers.log 2>&1 & w=$$!; \
	gone() { for i in $$(seq 100); do kill -0 $$1 2>/dev/null || return 0; sleep 0.1; done; kill $$1 2>/dev/null; wait $$1; }; \
	stop() { $(DASK_CTL) $$addr retire >>$$logs/shutdown.log 2>&1; gone $$w; \
	  $(DASK_CTL) $$addr down >>$$logs/shutdown.log 2>&1; gone $$s; wait 2>/dev/null; }; \
	trap 'stop; echo "interrupted; dask logs kept in $$logs"; exit 1' INT TERM; \
	echo "dask scheduler $$addr, 2 workers"; \
	if $(DASK_CTL) $$addr up >$$logs/start.log 2>&1; then \
	  $(VENV)/bin/margins campaign --data $(DATA) --out $(OUT) $(CONFIGS) --executor dask --scheduler $$addr; rc=$$?; \
	else echo "the dask cluster did not start (see $$logs)"; rc=1; fi; \
	stop; trap - INT TERM; \
	if [ $$rc -eq 0 ]; then rm -rf $$logs; echo "dask cluster stopped"; \
	else echo "dask cluster stopped; its logs are kept in $$logs"; fi; exit $$rc

# everything, slow tests included (wheel install, PDFs): what CI runs; on both cores like test-fast, the 15
# slowest tests listed so that growth shows early (the times measured are in the README)
test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile --durations=15

# `make test` three times while two busy processes load both cores (scripts/test-under-load; RUNS=, QUIET=1)
test-under-load: $(STAMP)
	scripts/test-under-load

# the development loop: the tests not marked slow, on both cores (pytest-xdist; a module's tests
# stay together in one worker, so module fixtures are built once)
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow" -n 2 --dist loadfile

bench: $(STAMP)
	$(PY) -m benchmarks

clean:
	rm -rf $(VENV) data reports evidence benchmarks/results build *.egg-info   # never DATA=/your/logs, OUT=, EVIDENCE=
