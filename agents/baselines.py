"""Classical baseline agents built on ``cubesat_env.control``, with SB3's ``predict`` signature
(``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``), so one
evaluation loop serves baselines and trained policies. Observations may be batched (N, obs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from cubesat_env.actuators import wheel_torque_from_body_torque
from cubesat_env.constants import MU_EARTH_M3_S2, WGS84_A_M
from cubesat_env.control import bdot_gain_optimal, bdot_rate, quaternion_pd_gains
from cubesat_env.envs.kernels import MAG_SCALE_T
from cubesat_env.envs.spec import EnvSpec


class BDotAgent:
    """Rate-form B-dot (Montalvo eq 68, normalised gain of Avanzini & Giulietti 2012) on the
    Detumble observation: m = k (omega x B) / |B|^2, scaled into the coil limits."""

    def __init__(self, spec: EnvSpec, gain_scale: float = 1.0):
        sc, o = spec.spacecraft, spec.orbit
        n = np.sqrt(MU_EARTH_M3_S2 / (WGS84_A_M + o.alt_km * 1e3) ** 3)
        j_min = float(np.linalg.eigvalsh(sc.inertia_b)[0])
        self.gain = gain_scale * float(bdot_gain_optimal(n, np.radians(o.inc_deg), j_min))
        self.limit = np.asarray(sc.magnetorquers.dipole_limit_am2, dtype=np.float64)
        self.rate_scale = np.radians(spec.params["rate_scale_deg_s"])

    def predict(self, obs, state=None, episode_start=None, deterministic=True
                ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        m = bdot_rate(obs[..., 3:6] * self.rate_scale, obs[..., :3] * MAG_SCALE_T, self.gain,
                      max_dipole_am2=self.limit)
        return (m / self.limit).astype(np.float32), state


class QuaternionPDAgent:
    """Quaternion-error PD (valid to 180 deg) on the Pointing observation, gains from a
    natural frequency and damping, with a slew-rate limit (Wie & Lu 1995: the rate command
    -Kd^-1 Kp q_v capped at max_rate_deg_s, so large slews turn about the eigenaxis at a bounded
    rate: the wheels' momentum capacity is respected and the star tracker, which tracks up to
    1 deg/s, keeps its fix) and the gyroscopic feed-forward omega x (J omega + h_w); body
    torque mapped to the wheels by the minimum-norm distribution, plus wheel-friction
    compensation from the tachometer speeds (the configured Coulomb and viscous model: without
    it the PD holds a ~1 deg offset against friction), scaled into the wheel torque limits
    (direction kept). max_rate_deg_s = inf gives the plain PD."""

    def __init__(self, spec: EnvSpec, wn_rad_s: float = 0.08, zeta: float = 0.9,
                 max_rate_deg_s: float = 0.8):
        if not max_rate_deg_s > 0:
            raise ValueError(f"max_rate_deg_s must be > 0 (inf: no limit), got {max_rate_deg_s}")
        sc = spec.spacecraft
        self.kp, self.kd = quaternion_pd_gains(sc.inertia_b, wn_rad_s, zeta)
        self.kd_inv_kp = np.linalg.solve(self.kd, self.kp)
        self.max_rate = np.radians(max_rate_deg_s)
        self.inertia = np.asarray(sc.inertia_b, dtype=np.float64)
        self.js = np.broadcast_to(np.asarray(sc.wheels.inertia_kgm2, float),
                                  (np.asarray(sc.wheels.axes_b).shape[0],))
        self.axes = np.asarray(sc.wheels.axes_b, dtype=np.float64)
        self.u_max = np.broadcast_to(np.asarray(sc.wheels.max_torque_nm, float),
                                     (self.axes.shape[0],))
        self.rate_scale = np.radians(spec.params["rate_scale_deg_s"])
        w = sc.wheels
        self.w_max = np.broadcast_to(np.asarray(w.max_speed_rad_s, float), self.u_max.shape)
        self.coulomb = np.broadcast_to(np.asarray(w.coulomb_nm, float), self.u_max.shape)
        self.viscous = np.broadcast_to(np.asarray(w.viscous_nms, float), self.u_max.shape)
        self.eps = np.broadcast_to(np.asarray(w.omega_eps_rad_s, float), self.u_max.shape)

    def predict(self, obs, state=None, episode_start=None, deterministic=True
                ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        wheel = obs[..., 10:] * self.w_max
        friction = self.coulomb * np.tanh(wheel / np.maximum(self.eps, 1e-12)) + (
            self.viscous * wheel)
        q_err = obs[..., :4]
        sign = np.where(q_err[..., :1] >= 0, 1.0, -1.0)
        w_err = obs[..., 4:7] * self.rate_scale
        w_ref = obs[..., 7:10] * self.rate_scale
        # rate command -Kd^-1 Kp q_v, capped in magnitude; tau = -Kd (w_err - w_c)
        w_c = -(self.kd_inv_kp @ (sign * q_err[..., 1:])[..., None])[..., 0]
        norm = np.linalg.norm(w_c, axis=-1, keepdims=True)
        w_c = w_c * np.minimum(1.0, self.max_rate / np.maximum(norm, 1e-300))
        tau = -(self.kd @ (w_err - w_c)[..., None])[..., 0]
        # feed-forward: gyroscopic omega x (J omega + h_w) and the tracking term
        # -J (w_err x w_ref) (the targets' reference accelerations are negligible)
        omega = w_err + w_ref
        h = (self.inertia @ omega[..., None])[..., 0] + (wheel * self.js) @ self.axes
        tau = tau + np.cross(omega, h) - (self.inertia @ np.cross(w_err, w_ref)[..., None])[..., 0]
        u = wheel_torque_from_body_torque(tau, self.axes) + friction
        scale = np.maximum(1.0, np.max(np.abs(u) / self.u_max, axis=-1, keepdims=True))
        return (u / scale / self.u_max).astype(np.float32), state
