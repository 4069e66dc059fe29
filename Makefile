# `make run` and `make test` build .venv/ at the repo root when it is missing.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

PLUGINS := plugins/feeding plugins/hair_grooming plugins/assembly

$(STAMP): pyproject.toml $(addsuffix /pyproject.toml,$(PLUGINS))
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e '.[test]' $(addprefix -e ,$(PLUGINS))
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
