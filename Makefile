# All set-up happens here: `make demo` and `make test` create .venv on first use and reuse it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
EXTRAS ?= dev,train,viz,zoo

.PHONY: demo test test-slow test-wheel test-oldest compile bench bench-basilisk lint venv clean \
	clean-cache
.PHONY: sweep-demo test-ray

$(STAMP): pyproject.toml constraints.txt Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS)]'
	touch $(STAMP)

venv: $(STAMP)

# Compile ahead: every task kernel once into numba's cache, so no first step compiles for
# minutes (rerun when a source changes; kernels still cached load in about a second).
COMPILED := $(VENV)/.compiled
$(COMPILED): $(STAMP) $(shell find cubesat_env agents -name '*.py')
	$(PY) -m cubesat_env.compile
	touch $(COMPILED)

compile: $(COMPILED)

DEMO_RUN := runs/detumble_ppo_demo
DEMO_OUT := runs/demo
# numba's OpenMP threads must not spin-wait while torch trains on the same 2 cores
TRAIN_ENV := OMP_WAIT_POLICY=PASSIVE

demo: $(COMPILED)
	$(PY) -m cubesat_env.demo
	rm -rf $(DEMO_RUN)
	$(TRAIN_ENV) $(PY) train.py --env CubeSat/Detumble-v0 --algo ppo --name demo --out runs
	$(TRAIN_ENV) $(PY) -m agents.benchmark --env CubeSat/Detumble-v0 --agents bdot $(DEMO_RUN) \
		--episodes 20 --seed 1000 --examples 2 --out $(DEMO_OUT) --rerun $(DEMO_OUT)/detumble.rrd
	@echo ""
	@echo "trained model:   $(DEMO_RUN)/model.zip (agents.rl.load_agent('$(DEMO_RUN)'))"
	@echo "benchmark table: $(DEMO_OUT)/benchmark.md, plots: $(DEMO_OUT)/distributions.png, $(DEMO_OUT)/examples.png"
	@echo "rerun recording: $(DEMO_OUT)/detumble.rrd (open: $(VENV)/bin/rerun $(DEMO_OUT)/detumble.rrd)"

test: $(COMPILED)
	$(PY) -m pytest -n 2 --dist loadfile -q

test-slow: $(COMPILED)
	$(PY) -m pytest -n 2 --dist loadfile -q -m slow

# The wheel as a user installs it: built, installed in a fresh venv outside the checkout and
# smoke-tested there (.ci/test-wheel, .ci/wheel_smoke.py).
test-wheel:
	PYTHON=$(PYTHON) bash .ci/test-wheel

# The oldest dependency versions pyproject.toml allows (constraints-oldest.txt) in their own
# venv, on a subset of the tests that exercises every dependency.
OLD_VENV := .venv-oldest
OLD_PY := $(OLD_VENV)/bin/python
OLD_STAMP := $(OLD_VENV)/.installed
OLDEST_TESTS ?= tests/test_packed.py tests/test_stack.py tests/test_rng.py tests/test_compile.py \
	tests/test_agents.py tests/test_train.py tests/test_viz_rerun.py tests/test_envs.py

$(OLD_STAMP): pyproject.toml constraints-oldest.txt Makefile
	test -x $(OLD_PY) || $(PYTHON) -m venv $(OLD_VENV)
	$(OLD_PY) -m pip install --quiet --upgrade pip
	$(OLD_PY) -m pip install --quiet -c constraints-oldest.txt -e '.[$(EXTRAS)]'
	touch $(OLD_STAMP)

# its own numba cache: another numba version would invalidate the in-tree one
test-oldest: $(OLD_STAMP)
	$(OLD_PY) -m pip list --format freeze | grep -iE \
		'^(numpy|numba|llvmlite|gymnasium|pyyaml|stable.baselines3|torch|rerun.sdk)=='
	NUMBA_CACHE_DIR=.numba_cache/oldest $(OLD_PY) -m pytest -q -p no:cacheprovider \
		$(OLDEST_TESTS)

bench: $(STAMP)
	$(PY) bench/run_all.py --modules

bench-basilisk: $(STAMP)
	test -x .venv-bsk/bin/python || $(PYTHON) -m venv .venv-bsk
	test -f .venv-bsk/.installed || { .venv-bsk/bin/python -m pip install --quiet -c constraints.txt -e '.[dev]' bsk && touch .venv-bsk/.installed; }
	$(PY) bench/run_all.py --modules --bsk-python .venv-bsk/bin/python

# Ray (docs/ray.md): the ray extra on top of the default ones, then a 4-trial sweep (minutes)
RAY_STAMP := $(VENV)/.installed-ray
$(RAY_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS),ray]'
	touch $(RAY_STAMP)

sweep-demo: $(RAY_STAMP)
	rm -rf sweeps/detumble_ppo_demo
	$(TRAIN_ENV) $(PY) -m agents.sweep configs/sweeps/detumble_ppo_demo.yaml --name demo
	@echo "summary: sweeps/detumble_ppo_demo/summary.md, plot: sweeps/detumble_ppo_demo/best_trials.png"

test-ray: $(RAY_STAMP)
	$(TRAIN_ENV) $(PY) -m pytest -q -m "" tests/test_ray.py

lint: $(STAMP)
	$(PY) -m ruff check cubesat_env tests bench agents train.py setup.py .ci/wheel_smoke.py

clean: clean-cache
	rm -rf $(VENV) $(OLD_VENV) build *.egg-info

clean-cache:  # numba's compiled kernels (recompiled on first use)
	find cubesat_env bench tests agents -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -rf .numba_cache
