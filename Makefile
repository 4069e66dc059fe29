# `make run` and `make test` build .venv/ at the repo root when it is missing.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml plugins/feeding/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e '.[test]' -e plugins/feeding
	touch $(STAMP)

.PHONY: venv run test reproduce bench
venv: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/empc run configs/feeding.yaml

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q

reproduce: $(STAMP)
	$(VENV)/bin/empc reproduce --out out/paper_sim --rollouts 30

bench: $(STAMP)
	$(VENV)/bin/empc bench --json
