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

.PHONY: venv run test test-fast reproduce bench mutate
venv: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/empc run configs/feeding.yaml

# The whole suite on xdist workers (one chromium each); a test running past the `timeout` in
# pyproject.toml fails naming itself. `make test-fast`, the edit loop, leaves out the tiers that
# are slow by nature (docs/testing.md). TEST_WORKERS=0 runs in one process.
# Four workers on two cores: about half of the suite's time is spent waiting (a page's own
# timing, a robot's playback), and two more workers fill it. Bytecode is cached for the tests
# even where PYTHONDONTWRITEBYTECODE is set: each worker and each command a test starts would
# otherwise compile the project and rewrite every test's asserts anew (8.6 s -> 4.0 s for
# collection alone, docs/testing.md).
TEST_WORKERS ?= 4
FAST := not browser and not realtime and not subprocess and not slow
PYTEST := env -u PYTHONDONTWRITEBYTECODE $(VENV)/bin/python -m pytest

test: $(STAMP)
	$(PYTEST) -q -n $(TEST_WORKERS) --dist loadgroup $(PYTEST_ARGS)

test-fast: $(STAMP)
	$(PYTEST) -q -n $(TEST_WORKERS) --dist loadgroup -m "$(FAST)" $(PYTEST_ARGS)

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
