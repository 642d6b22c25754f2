# The two commands of the README: `make run` and `make test`. Both work on a fresh
# machine: they create .venv when missing and install the project with its dev extras.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.planlab-installed

.PHONY: run test browser figures bench speed load clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# API + worker pool + workbench on the embedded SQLite default, environments/ preloaded.
run: $(STAMP)
	$(VENV)/bin/planlab serve

# The browser tests drive Debian's chromium (never `playwright install`).
browser:
	@test -x /usr/bin/chromium || { [ "$$(id -u)" = 0 ] && (apt-get update -qq; DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null); } || echo "make: chromium could not be installed; the browser tests will say so"

test: $(STAMP) browser
	$(PY) -m pytest -q

# Plan every environment with all seven heuristics and draw them into out/.
figures: $(STAMP)
	$(VENV)/bin/planlab figures environments --out out

bench: $(STAMP)
	$(VENV)/bin/planlab bench --out out/bench

speed: $(STAMP)
	$(PY) benchmarks/speed.py

load: $(STAMP)
	$(PY) benchmarks/load_jobs.py

clean:
	rm -rf out .pytest_cache .hypothesis
