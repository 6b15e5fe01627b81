# All set-up happens here: `make demo` and `make test` create .venv on first use and reuse it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
EXTRAS ?= dev,train,viz

.PHONY: demo test test-slow bench lint venv clean

$(STAMP): pyproject.toml constraints.txt Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS)]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m cubesat_env.demo
	$(PY) -m agents.evaluate --env CubeSat/Detumble-v0 --episodes 32

test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile -q

test-slow: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile -q -m slow

bench: $(STAMP)
	$(PY) bench/bench_dynamics.py
	$(PY) bench/bench_simulator.py
	$(PY) bench/bench_magnetic.py
	$(PY) bench/bench_determination.py
	$(PY) bench/bench_estimation.py
	$(PY) bench/bench_envs.py

lint: $(STAMP)
	$(PY) -m ruff check cubesat_env tests bench

clean:
	rm -rf $(VENV) build *.egg-info
