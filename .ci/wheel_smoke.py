"""Smoke test of the installed wheel, run by .ci/test-wheel from a folder outside the checkout.

    python wheel_smoke.py core    # after `pip install cubesat_env-*.whl` (core dependencies)
    python wheel_smoke.py train   # after `pip install cubesat_env-*.whl[train,viz]`

core: the package and its default configs come from site-packages; every registered CubeSat
env id is made, reset and stepped (single env and native vector env) and renders an
(H, W, 3) uint8 rgb_array frame; compiled kernels are cached outside site-packages.
train: every console script answers --help; cubesat-train trains PPO for 2k steps,
cubesat-benchmark runs 2 episodes with the trained agent and B-dot, and agents.rl.load_agent
loads the run and acts. Every failure is collected and printed; the exit status is 1 if any.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import time
import traceback
from pathlib import Path

FAILURES: list[str] = []
SITE = Path(sysconfig.get_paths()["purelib"]).resolve()
BIN = Path(sys.executable).parent


def check(what: str):
    """Decorator: run the check, record a failure (with the traceback) instead of stopping."""
    def wrap(fn):
        def run(*a, **k):
            t0 = time.perf_counter()
            try:
                out = fn(*a, **k)
            except Exception as e:  # noqa: BLE001 - every failure is reported at the end
                FAILURES.append(f"{what}: {type(e).__name__}: {e}")
                traceback.print_exc()
                print(f"FAIL {what}", flush=True)
                return None
            print(f"ok   {what} ({time.perf_counter() - t0:.1f} s)", flush=True)
            return out
        return run
    return wrap


def env_ids() -> list[str]:
    import gymnasium as gym

    import cubesat_env  # noqa: F401 - registers the ids

    ids = sorted(i for i in gym.registry if i.startswith("CubeSat/"))
    assert ids, "no CubeSat/* env id registered"
    return ids


@check("cubesat_env, agents and the default configs are imported from site-packages")
def installed_from_site_packages():
    import agents
    import cubesat_env
    from cubesat_env.config import CONFIG_DIR

    for name, path in (("cubesat_env", cubesat_env.__file__), ("agents", agents.__file__),
                       ("configs", CONFIG_DIR)):
        p = Path(path).resolve()
        assert SITE in p.parents, f"{name} comes from {p}, not from {SITE}"
    for f in ("spacecraft/3U.yaml", "orbits/leo_500.yaml", "tasks/pointing.yaml",
              "hyperparams/ppo.yaml"):
        assert (CONFIG_DIR / f).is_file(), f"{f} missing from the installed configs"


@check("first step after cubesat-compile (kernels from the cache)")
def first_step_time():
    import gymnasium as gym

    t0 = time.perf_counter()
    env = gym.make("CubeSat/Pointing-v0")
    env.reset(seed=0)
    t1 = time.perf_counter()
    env.step(env.action_space.sample())
    t2 = time.perf_counter()
    print(f"     Pointing-v0: make + reset {t1 - t0:.2f} s, first step {t2 - t1:.2f} s")
    env.close()


def make_step(env_id: str):
    import gymnasium as gym
    import numpy as np

    @check(f"{env_id}: make, reset, step (single env and native vector env)")
    def run():
        env = gym.make(env_id)
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs), f"first observation {obs} out of space"
        env.action_space.seed(0)
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.isfinite(reward), "non-finite step output"
        env.close()
        venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (2,) + env.observation_space.shape, obs.shape
        obs, reward, *_ = venv.step(venv.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        venv.close()

    @check(f"{env_id}: render_mode='rgb_array' renders an (H, W, 3) uint8 frame")
    def render():
        try:
            env = gym.make(env_id, render_mode="rgb_array")
            env.reset(seed=0)
            frame = env.render()
        except (TypeError, NotImplementedError) as e:
            raise AssertionError(f"rgb_array rendering is not available in this build "
                                 f"(gym.make(..., render_mode='rgb_array').render() raised "
                                 f"{type(e).__name__}: {e})") from None
        assert isinstance(frame, np.ndarray), f"render() returned {type(frame).__name__}"
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8, \
            f"render() returned shape {frame.shape} dtype {frame.dtype}, not (H, W, 3) uint8"
        assert frame.std() > 0, "render() returned a blank frame"
        env.close()

    run()
    render()


@check("compiled kernels are cached in the per-user folder, none in site-packages")
def cache_outside_site_packages():
    from cubesat_env import _layout

    in_site = sorted(str(p) for p in (SITE / "cubesat_env").rglob("*.nbi"))
    assert not in_site, f"numba wrote into site-packages: {in_site[:3]}"
    user = Path(os.environ["NUMBA_CACHE_DIR"])  # the per-user folder of this source's hash
    assert user == _layout.tree_cache_dir(), (user, _layout.tree_cache_dir())
    assert user.parent == _layout.user_cache_dir(), (user, _layout.user_cache_dir())
    assert any(user.rglob("*.nbi")), f"no kernel cached in {user}"


def sh(*cmd: str, timeout: float = 900) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stdout[-2000:]}\n"
                           f"{r.stderr[-3000:]}")
    return r.stdout


def console_scripts():
    for name in ("cubesat-train", "cubesat-benchmark", "cubesat-rollout", "cubesat-demo",
                 "cubesat-compile"):
        check(f"{name} --help")(lambda n=name: sh(str(BIN / n), "--help", timeout=120))()


RUN = Path("runs") / "detumble_ppo_smoke"


@check("cubesat-train: PPO on CubeSat/Detumble-v0, 2k steps")
def train():
    sh(str(BIN / "cubesat-train"), "--env", "CubeSat/Detumble-v0", "--algo", "ppo",
       "--n-envs", "4", "--total-steps", "2000", "--hyperparams", "n_steps=250",
       "batch_size=500", "--eval-episodes", "2", "--name", "smoke", "--out", "runs",
       "--no-progress")
    assert (RUN / "model.zip").is_file(), f"no {RUN}/model.zip"


@check("cubesat-benchmark: 2 episodes, the trained agent and B-dot")
def benchmark():
    out = sh(str(BIN / "cubesat-benchmark"), "--env", "CubeSat/Detumble-v0", "--agents",
             "bdot", str(RUN), "--episodes", "2", "--out", "bench", "--no-progress")
    assert Path("bench", "benchmark.md").is_file(), out


@check("agents.rl.load_agent loads the trained run and acts on a raw observation")
def load():
    import gymnasium as gym
    import numpy as np

    from agents.rl import load_agent

    agent = load_agent(RUN)
    env = gym.make("CubeSat/Detumble-v0")
    obs, _ = env.reset(seed=3)
    action, _ = agent.predict(obs, deterministic=True)
    assert env.action_space.shape == np.shape(action), (env.action_space.shape, np.shape(action))
    env.step(action)


def main(part: str) -> int:
    print(f"wheel smoke test ({part}) in {os.getcwd()}, Python {sys.version.split()[0]}, "
          f"site-packages {SITE}", flush=True)
    if "PYTHONPATH" in os.environ:
        FAILURES.append(f"PYTHONPATH is set ({os.environ['PYTHONPATH']}): not an installed test")
    if part == "core":
        installed_from_site_packages()
        first_step_time()
        for env_id in env_ids():
            make_step(env_id)
        cache_outside_site_packages()
    elif part == "train":
        console_scripts()
        train()
        if (RUN / "model.zip").is_file():
            benchmark()
            load()
    else:
        raise SystemExit(f"unknown part {part!r}: core or train")
    if FAILURES:
        print(f"\nwheel smoke test ({part}): {len(FAILURES)} failure(s):", file=sys.stderr)
        for f in FAILURES:
            print(f"  - {f}", file=sys.stderr)
        return 1
    print(f"wheel smoke test ({part}): all checks passed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "core"))
