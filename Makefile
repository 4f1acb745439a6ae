# PPLC: two commands on a fresh machine (Python 3.11):
#   make reproduce   install (if needed) and run the whole study (snakemake --cores 2)
#   make test        install (if needed) and run the test suite
#   make reproduce PROFILE=slurm   the study through a Snakemake profile (workflow/profiles/slurm)
#   make unlock      after a study was killed: remove Snakemake's lock, then run the same command again
#   make test-slurm  the smoke DAG on a single-node SLURM cluster started here (root; docs/slurm.md)
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
CORES ?= 2
# A Snakemake profile under workflow/profiles/ (e.g. slurm) replaces --cores $(CORES) when set.
PROFILE ?=
STAMP := $(VENV)/.pplc-installed

.PHONY: setup chromium reproduce test test-slurm lint smoke unlock report clean-results

setup: $(STAMP) chromium

# Headless Chromium for the report and MLflow UI tests: installed with apt where that works (root, as
# on CI); elsewhere a hint, since the tests skip without a browser unless CI is set.
chromium:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  { if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	      echo "setup: installing chromium (apt-get)"; \
	      { apt-get update -qq && apt-get install -y -qq chromium >/dev/null; } || { echo "setup: FAILED at step: apt-get install chromium" >&2; exit 1; }; \
	    else echo "setup: no chromium; install it (Debian/Ubuntu: sudo apt-get install chromium) or set CHROMIUM=/path/to/chrome"; fi; }

# Re-run the install whenever the pinned requirements or the build script change. The offline RL
# baselines (d3rlpy, minari) go in with --no-deps: d3rlpy pins an older gymnasium (docs/offline.md).
$(STAMP): environment.txt environment-nodeps.txt scripts/install_minepy.sh pyproject.toml
	@set -e; \
	step() { echo "setup: $$1"; }; \
	fail() { echo "setup: FAILED at step: $$1" >&2; exit 1; }; \
	if [ ! -x $(PY) ]; then step "creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV) || fail "create venv"; fi; \
	step "installing pinned requirements (environment.txt)"; \
	$(PY) -m pip install -q --disable-pip-version-check -r environment.txt || fail "pip install -r environment.txt"; \
	step "installing the offline RL baselines without their dependencies (environment-nodeps.txt)"; \
	$(PY) -m pip install -q --disable-pip-version-check --no-deps -r environment-nodeps.txt \
	  || fail "pip install --no-deps -r environment-nodeps.txt"; \
	step "building minepy from its sdist"; \
	bash scripts/install_minepy.sh $(VENV) || fail "minepy build"; \
	step "installing the pplc package (editable)"; \
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e . >$(VENV)/pip-editable.log 2>&1 \
	  || { cat $(VENV)/pip-editable.log; fail "pip install -e ."; }; \
	$(PY) -c "import torch, minepy, mlflow, snakemake, pplc, d3rlpy, minari" || fail "import check"; \
	touch $(STAMP); step "done"

reproduce: setup
	$(VENV)/bin/snakemake $(if $(PROFILE),--profile workflow/profiles/$(PROFILE),--cores $(CORES))

test: lint
	$(VENV)/bin/pytest -q

# Not part of `make test`: starts (and stops) a SLURM cluster on this machine; see docs/slurm.md.
test-slurm: setup
	VENV=$(VENV) CORES=$(CORES) bash scripts/slurm/test_slurm.sh

lint: setup
	$(VENV)/bin/ruff check pplc tests benchmarks
	$(VENV)/bin/ruff format --check pplc tests benchmarks
	$(VENV)/bin/snakefmt --check Snakefile workflow/rules

smoke: setup
	$(VENV)/bin/snakemake --cores $(CORES) --configfile tests/smoke.yaml

unlock: setup
	$(VENV)/bin/snakemake --unlock

report: setup
	$(VENV)/bin/snakemake --cores 1 --report results/report.html

clean-results:
	rm -rf results
