"""Property-based fuzz of the configuration schemas: the shipped spacecraft, orbit and task
YAMLs with values mutated (wrong types, negatives, zeros, huge values, NaN/inf, strings, lists,
scaled by powers of ten, dropped, misspelt and unknown keys). Any input either loads or raises
ConfigError (never another exception), and one that loads runs 100 steps of a 3-lane vector env
with random actions without a non-finite observation, reward or state (never a
FloatingPointError)."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cubesat_env.config import ConfigError  # noqa: E402
from cubesat_env.envs import (  # noqa: E402
    DetumbleVectorEnv,
    GroundTargetVectorEnv,
    MissionVectorEnv,
    PointingVectorEnv,
)

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
VECTOR = {"detumble": DetumbleVectorEnv, "pointing": PointingVectorEnv,
          "mission": MissionVectorEnv, "ground_target": GroundTargetVectorEnv}


def _load(folder: str) -> dict[str, dict]:
    return {p.stem: yaml.safe_load(p.read_text())
            for p in sorted((CONFIGS / folder).glob("*.yaml"))}


SPACECRAFT, ORBITS, TASKS = _load("spacecraft"), _load("orbits"), _load("tasks")

HOSTILE = [None, True, False, "abc", "", "1.5", [], [1.0], [1.0, 2.0, 3.0], [[1.0, 2.0], [3.0]],
           {"a": 1}, {}, 0, 0.0, -1, -1e-9, 1e-300, 1e300, -1e300, 10**400, math.nan, math.inf,
           -math.inf, [math.nan, 0.0, 0.0], [math.inf, 1.0, 1.0], 5, "all", "none", ["aero"]]


def _paths(node, prefix=()):
    """Every key path (dict keys and list indices) of a YAML tree."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        yield prefix + (k,)
        if isinstance(v, (dict, list)):
            yield from _paths(v, prefix + (k,))


def _scale(v, factor):
    if isinstance(v, bool):
        return v
    if isinstance(v, (int, float)):
        return v * factor if abs(v) < 1e300 else v
    if isinstance(v, list):
        return [_scale(e, factor) for e in v]
    return v


@st.composite
def mutated(draw, tree: dict) -> dict:
    """tree with 1 to 3 mutations."""
    tree = copy.deepcopy(tree)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(tree))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = tree
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        kind = draw(st.sampled_from(["value", "value", "scale", "scale", "nudge", "negate",
                                     "drop", "misspell", "add"]))
        if kind == "value":
            parent[key] = copy.deepcopy(draw(st.sampled_from(HOSTILE) | st.floats(
                allow_nan=True) | st.integers(-10**6, 10**6)))
        elif kind == "scale":
            parent[key] = _scale(parent[key], 10.0 ** draw(st.integers(-8, 8)))
        elif kind == "nudge":  # mostly still valid: extreme but accepted values
            parent[key] = _scale(parent[key], draw(st.sampled_from([0.3, 0.5, 2.0, 3.0])))
        elif kind == "negate":
            parent[key] = _scale(parent[key], -1.0)
        elif kind == "drop":
            if isinstance(parent, dict):
                del parent[key]
            else:
                parent.pop(key)
        elif kind == "misspell" and isinstance(parent, dict):
            parent[str(key)[:-1] + "x"] = parent.pop(key)
        elif kind == "add" and isinstance(parent, dict):
            parent["extra_key"] = copy.deepcopy(draw(st.sampled_from(HOSTILE)))
    return tree


@st.composite
def configs(draw):
    task = draw(st.sampled_from(sorted(TASKS)))
    sections = draw(st.sets(st.sampled_from(["spacecraft", "orbit", "task"]), min_size=1))
    sc = SPACECRAFT[draw(st.sampled_from(sorted(SPACECRAFT)))]
    orbit = ORBITS[draw(st.sampled_from(sorted(ORBITS)))]
    tk = TASKS[task]
    if "spacecraft" in sections:
        sc = draw(mutated(sc))
    if "orbit" in sections:
        orbit = draw(mutated(orbit))
    if "task" in sections:
        tk = draw(mutated(tk))
    return task, sc, orbit, tk


def check_config(task, sc, orbit, tk, seed: int = 0) -> None:
    """Loads or raises ConfigError; a loaded one stays finite for 100 steps of 3 lanes."""
    try:
        env = VECTOR[task](num_envs=3, spacecraft=sc, orbit=orbit, task_config=tk)
    except ConfigError:
        return
    obs, _ = env.reset(seed=seed)
    assert np.all(np.isfinite(obs))
    rng = np.random.default_rng(seed)
    for _ in range(100):
        obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert np.all(env.core.ok)  # no lane's physics went non-finite (even if it is reset)
    core = env.core
    for arr in (core.state.q_bi, core.state.omega_bi_b, core.state.r_i, core.state.wheel_rate):
        assert np.all(np.isfinite(arr))


FUZZ = settings(deadline=None, derandomize=True, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@settings(FUZZ, max_examples=200)
@given(configs())
def test_mutated_configs_load_or_raise_config_error(cfg):
    check_config(*cfg)


@pytest.mark.slow
@settings(FUZZ, max_examples=3000, derandomize=False)
@given(configs(), st.integers(0, 2**31))
def test_mutated_configs_load_or_raise_config_error_long(cfg, seed):
    check_config(*cfg, seed=seed)


def test_the_shipped_configs_load_and_run():
    for task in TASKS:
        for sc in SPACECRAFT.values():
            if task != "detumble" and "reaction_wheels" not in sc:
                continue
            check_config(task, sc, ORBITS["leo_500"], TASKS[task])
