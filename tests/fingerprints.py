"""Fingerprints of seeded trajectories: a refactor that must not change the physics, the
observations, the rewards or the info keeps them bit-identical.

``python -m tests.fingerprints --record`` writes ``tests/data/fingerprints.json``;
``python -m tests.fingerprints`` compares the current code with it and names what differs.
A fingerprint is the SHA-256 of every observation, reward, flag and info value of a seeded
run (single env and a 4-lane vector env per task, seeded random actions); the file also keeps
a few observations in full so that tests/test_fingerprints.py can compare them with a
tolerance on any CPU (the hashes are exact only on the CPU and numba build that recorded them).
A deliberate change of behaviour re-records the file in its own commit and says so.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from cubesat_env.tasks import ENV_ID

DATA = Path(__file__).resolve().parent / "data" / "fingerprints.json"
SEED = 12345
STEPS = {ENV_ID["detumble"]: 300, ENV_ID["pointing"]: 120, ENV_ID["mission"]: 300,
         ENV_ID["ground_target"]: 120}
SAMPLE_EVERY = 20


def _update(h, x) -> None:
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64))
    h.update(a.tobytes())


def _info_items(info: dict):
    for key in sorted(info):
        v = info[key]
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            continue
        yield key, a


def run(env_id: str, steps: int | None = None) -> dict:
    """Fingerprint of env_id: single env and a 4-lane vector env, ``steps`` steps each."""
    import gymnasium as gym

    import cubesat_env  # noqa: F401  (registers the ids)

    steps = STEPS[env_id] if steps is None else steps
    out: dict = {}
    env = gym.make(env_id).unwrapped
    rng = np.random.default_rng(SEED)
    h = hashlib.sha256()
    obs, info = env.reset(seed=SEED)
    samples = [obs.tolist()]
    _update(h, obs)
    keys = []
    for t in range(steps):
        action = rng.uniform(-1.0, 1.0, env.action_space.shape)
        obs, reward, term, trunc, info = env.step(action)
        _update(h, obs)
        _update(h, [reward, term, trunc])
        for key, a in _info_items(info):
            if t == 0:
                keys.append(key)
            _update(h, a)
        if (t + 1) % SAMPLE_EVERY == 0:
            samples.append(obs.tolist())
        if term or trunc:
            obs, info = env.reset()
            _update(h, obs)
    out["single"] = {"sha256": h.hexdigest(), "obs_samples": samples, "info_keys": keys}
    env.close()

    venv = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    rng = np.random.default_rng(SEED)
    h = hashlib.sha256()
    obs, info = venv.reset(seed=SEED)
    _update(h, obs)
    for _ in range(steps // 2):
        action = rng.uniform(-1.0, 1.0, venv.action_space.shape)
        obs, reward, term, trunc, info = venv.step(action)
        for x in (obs, reward, term, trunc):
            _update(h, x)
        for _, a in _info_items(info):
            _update(h, a)
    out["vector"] = {"sha256": h.hexdigest(), "last_obs": obs.tolist()}
    venv.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--record", action="store_true", help="write tests/data/fingerprints.json")
    ap.add_argument("ids", nargs="*", default=list(STEPS), help="env ids (default: all)")
    args = ap.parse_args(argv)
    current = {i: run(i) for i in args.ids}
    if args.record:
        old = json.loads(DATA.read_text()) if DATA.is_file() else {}
        old.update(current)
        DATA.write_text(json.dumps(old, indent=1) + "\n")
        print(f"recorded {', '.join(args.ids)} in {DATA}")
        return 0
    ref = json.loads(DATA.read_text())
    bad = 0
    for i, fp in current.items():
        for part in ("single", "vector"):
            same = fp[part]["sha256"] == ref[i][part]["sha256"]
            bad += not same
            print(f"{i:24s} {part:7s} {'identical' if same else 'DIFFERS'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
