# Two set-up commands: `make demo` (the main job) and `make test` (the tests).
# Each creates .venv with `python3 -m venv` and installs the project (editable, with the
# extras it needs) when .venv is missing or pyproject.toml or this Makefile changed since the last install.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test bench venv clean

$(STAMP): pyproject.toml Makefile
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,figures,fast]'
	# MAVProxy is a test-only client: its declared dependencies (OpenCV, VTK, ...) are GUI and
	# vision libraries a console session does not need, so it is installed without them (its
	# runtime needs, pymavlink and pyserial, are project dependencies).
	$(PY) -m pip install --quiet --no-deps MAVProxy==1.8.75
	# The generated dialect's bytecode, as a regular installation writes it: compiling its 2 MB
	# of source at every start costs a process about 80 MB (docs/performance.md#footprint).
	$(PY) -m compileall -q mavlink_bridge/dialect
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m tools.demo

# Both cores: pytest-xdist, two workers (every test picks its own ports); the long and the
# real-time test modules share one worker (tests/conftest.py).
test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadgroup

bench: $(STAMP)
	$(PY) -m tools.bench all --json bench.json

clean:
	rm -rf $(VENV) build *.egg-info
