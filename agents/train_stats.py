"""Training statistics of the lanes between evaluations (for train.py's metrics.csv).

Detumble episodes last up to 17,000 steps and rarely end inside a rollout, so SB3's
episode statistics stay empty for most of a run. :class:`RolloutStats` wraps the SB3 adapter
(under VecNormalize: raw rewards) and accumulates, over every lane-step since the last
:meth:`RolloutStats.pop`:

* ``train_reward_per_step``: mean raw reward per lane-step;
* ``train_reward_state`` / ``train_reward_effort``: mean of those reward terms per lane-step;
* ``train_rate_deg_s`` (detumble) or ``train_att_err_deg`` (pointing, mission): mean true body
  rate [deg/s] or true attitude error to the target [deg];
* ``train_in_success_frac``: fraction of lane-steps inside the success region (rate below
  ``success_rate_deg_s``, or error below ``success_error_deg``), whether or not the dwell is
  complete;
* ``train_episodes``, ``train_ep_success_frac``: episodes that ended in the window, and the
  fraction of them that reached success (empty when none ended).

Lanes that end are reset inside ``step_wait``; their figures at that step are taken from the
terminal ``info`` (the state before the reset), the others from the core's info rows.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from cubesat_env.envs import kernels as K


class RolloutStats(VecEnvWrapper):
    """Accumulates per-lane-step figures of a CubeSatSB3VecEnv (possibly under VecMonitor)."""

    def __init__(self, venv):
        super().__init__(venv)
        core = venv.unwrapped.core
        self.core = core
        self.pointing = core.is_pointing
        p = core.spec.params
        self.key = "att_err_deg" if self.pointing else "rate_deg_s"
        self.key_col = K.I_ATT_ERR if self.pointing else K.I_RATE
        self.threshold = float(p["success_error_deg"] if self.pointing
                               else p["success_rate_deg_s"])
        self._clear()

    def _clear(self) -> None:
        self.n = 0
        self.sums = {"reward": 0.0, "state": 0.0, "effort": 0.0, "key": 0.0, "in": 0.0}
        self.episodes = 0
        self.successes = 0

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        c = self.core
        key = c.inf[:, self.key_col].astype(np.float64)
        state = c.terms[:, 0].astype(np.float64)
        effort = c.terms[:, 1].astype(np.float64)
        for k in np.flatnonzero(dones):
            info = infos[k]
            key[k] = info[self.key]
            state[k] = info["reward_terms"]["state"]
            effort[k] = info["reward_terms"]["effort"]
            self.episodes += 1
            self.successes += bool(info["success"])
        s = self.sums
        s["reward"] += float(np.sum(rewards, dtype=np.float64))
        s["state"] += float(state.sum())
        s["effort"] += float(effort.sum())
        s["key"] += float(key.sum())
        s["in"] += float(np.count_nonzero(key < self.threshold))
        self.n += len(rewards)
        return obs, rewards, dones, infos

    @property
    def lane_steps(self) -> int:
        """Lane-steps accumulated since the last pop."""
        return self.n

    def pop(self) -> dict:
        """The window's figures (empty strings when the window is empty), then a new window."""
        n, s = self.n, self.sums
        out: dict = {
            "train_reward_per_step": s["reward"] / n if n else "",
            "train_reward_state": s["state"] / n if n else "",
            "train_reward_effort": s["effort"] / n if n else "",
            f"train_{self.key}": s["key"] / n if n else "",
            "train_in_success_frac": s["in"] / n if n else "",
            "train_episodes": self.episodes,
            "train_ep_success_frac": self.successes / self.episodes if self.episodes else "",
        }
        self._clear()
        return out

    @staticmethod
    def columns(task: str) -> list[str]:
        key = "rate_deg_s" if task == "detumble" else "att_err_deg"
        return ["train_reward_per_step", "train_reward_state", "train_reward_effort",
                f"train_{key}", "train_in_success_frac", "train_episodes",
                "train_ep_success_frac"]
