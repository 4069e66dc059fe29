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

.PHONY: venv run test reproduce bench mutate
venv: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/empc run configs/feeding.yaml

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q

reproduce: $(STAMP)
	$(VENV)/bin/empc reproduce --out out/paper_sim --rollouts 30

bench: $(STAMP)
	$(VENV)/bin/empc bench --json

# Mutation testing (slow, not part of CI): mutmut over the models, the controller, the metrics,
# the aggregation and the session, in a copy of the working tree (build/mutate); see
# docs/testing.md. Extra mutmut arguments, e.g. one module: make mutate MUTMUT_ARGS='empc_core.session*'
mutate: $(STAMP)
	$(VENV)/bin/pip install --quiet 'mutmut>=3.2'
	mkdir -p build/mutate
	git ls-files -co --exclude-standard -z | tar --null --ignore-failed-read -T - -cf - 2>/dev/null | tar -xf - -C build/mutate
	cp mutmut.cfg build/mutate/setup.cfg
	cd build/mutate && nice -n 19 ../../$(VENV)/bin/mutmut run --max-children 2 $(MUTMUT_ARGS); \
		../../$(VENV)/bin/mutmut results
