# All set-up happens here: `make demo` and `make test` create .venv on first use and reuse it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
EXTRAS ?= dev,train,viz,zoo

.PHONY: demo test test-slow bench bench-basilisk lint venv clean clean-cache

$(STAMP): pyproject.toml constraints.txt Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS)]'
	touch $(STAMP)

venv: $(STAMP)

DEMO_RUN := runs/detumble_ppo_demo
DEMO_OUT := runs/demo
# numba's OpenMP threads must not spin-wait while torch trains on the same 2 cores
TRAIN_ENV := OMP_WAIT_POLICY=PASSIVE

demo: $(STAMP)
	$(PY) -m cubesat_env.demo
	rm -rf $(DEMO_RUN)
	$(TRAIN_ENV) $(PY) train.py --env CubeSat/Detumble-v0 --algo ppo --name demo --out runs
	$(TRAIN_ENV) $(PY) -m agents.benchmark --env CubeSat/Detumble-v0 --agents bdot $(DEMO_RUN) \
		--episodes 20 --seed 1000 --examples 2 --out $(DEMO_OUT) --rerun $(DEMO_OUT)/detumble.rrd
	@echo ""
	@echo "trained model:   $(DEMO_RUN)/model.zip (agents.rl.load_agent('$(DEMO_RUN)'))"
	@echo "benchmark table: $(DEMO_OUT)/benchmark.md, plots: $(DEMO_OUT)/distributions.png, $(DEMO_OUT)/examples.png"
	@echo "rerun recording: $(DEMO_OUT)/detumble.rrd (open: $(VENV)/bin/rerun $(DEMO_OUT)/detumble.rrd)"

test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile -q

test-slow: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile -q -m slow

bench: $(STAMP)
	$(PY) bench/run_all.py --modules

bench-basilisk: $(STAMP)
	test -x .venv-bsk/bin/python || $(PYTHON) -m venv .venv-bsk
	test -f .venv-bsk/.installed || { .venv-bsk/bin/python -m pip install --quiet -c constraints.txt -e '.[dev]' bsk && touch .venv-bsk/.installed; }
	$(PY) bench/run_all.py --modules --bsk-python .venv-bsk/bin/python

lint: $(STAMP)
	$(PY) -m ruff check cubesat_env tests bench agents train.py

clean: clean-cache
	rm -rf $(VENV) build *.egg-info

clean-cache:  # numba's compiled kernels (recompiled on first use)
	find cubesat_env bench tests agents -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -rf .numba_cache
