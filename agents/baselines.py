"""Classical baseline agents built on ``cubesat_env.control``, with SB3's ``predict`` signature
(``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``), so one
evaluation loop serves baselines and trained policies. Observations may be batched (N, obs).

Every agent reads the observation through the env's declared layout (``spec.obs_layout``: field
name -> columns, :mod:`cubesat_env.tasks`), never through fixed column numbers, so an optional
field (the error features, the power fields) cannot shift what it reads."""

from __future__ import annotations

from typing import Any

import numpy as np

from cubesat_env.actuators import wheel_torque_from_body_torque
from cubesat_env.constants import MU_EARTH_M3_S2, WGS84_A_M
from cubesat_env.control import (
    MODE_DETUMBLE,
    MODE_SUN_ACQUISITION,
    bdot_gain_optimal,
    bdot_rate,
    make_mode_state,
    mode_manager_step,
    momentum_dump,
    quaternion_pd_gains,
    sun_acquisition_torque,
)
from cubesat_env.envs.kernels import ALPHA_TIME_S, MAG_SCALE_T
from cubesat_env.envs.spec import TaskConfig


def _fraction_of_limit(u: np.ndarray, u_max: np.ndarray) -> np.ndarray:
    """Wheel torques (..., W) as fractions of their limits, scaled down together (direction
    kept) so that none exceeds 1."""
    scale = np.maximum(1.0, np.max(np.abs(u) / u_max, axis=-1, keepdims=True))
    return u / scale / u_max


def obs_fields(spec: TaskConfig, names: tuple[str, ...]) -> dict[str, slice]:
    """The columns of the named observation fields of the env configured by ``spec``
    (``spec.obs_layout``); ValueError naming a field this task does not observe."""
    lay = spec.obs_layout
    missing = [n for n in names if n not in lay]
    if missing:
        raise ValueError(f"the {spec.task} observation has no field(s) {missing} (its fields: "
                         f"{list(lay)})")
    return {n: lay[n] for n in names}


#: B-dot saturation forms of :class:`BDotAgent`
BDOT_SATURATIONS = ("scale", "clip", "sign")
#: the range of BDotAgent's inertia_weight p
INERTIA_WEIGHT_RANGE = (0.0, 2.0)


def check_bdot_params(gain_scale: float, saturation: str, inertia_weight: float = 0.0,
                      saturations: tuple[str, ...] = BDOT_SATURATIONS, prefix: str = "") -> None:
    """ValueError naming the parameter (``prefix`` + its name) for a B-dot gain scale that is
    not finite and > 0, a saturation form not in ``saturations`` or an inertia weight outside
    INERTIA_WEIGHT_RANGE."""
    if saturation not in saturations:
        raise ValueError(f"{prefix}saturation must be one of {saturations}, got {saturation!r}")
    if not (np.isfinite(gain_scale) and gain_scale > 0):
        raise ValueError(f"{prefix}gain_scale must be finite and > 0, got {gain_scale!r}")
    lo, hi = INERTIA_WEIGHT_RANGE
    if not (np.isfinite(inertia_weight) and lo <= inertia_weight <= hi):
        raise ValueError(f"{prefix}inertia_weight must be in [{lo:g}, {hi:g}], got "
                         f"{inertia_weight!r}")


class BDotAgent:
    """Rate-form B-dot (Montalvo eq 68, normalised gain of Avanzini & Giulietti 2012) on the
    Detumble observation: m = k (omega x B) / |B|^2 with k = gain_scale times the optimal
    gain of ``cubesat_env.control.bdot_gain_optimal``, brought into the coil limits by
    ``saturation``:
      "scale" (default): linear, then all coils scaled by one factor so none exceeds its
        limit (direction kept; at high gain the largest coil runs at its limit);
      "clip": linear, each coil clipped to its limit (at high gain the per-coil sign law);
      "sign": bang-bang, m_j = m_max_j sign((omega x B)_j), every coil at its limit
        whenever its component is non-zero (the gain plays no part).
    Every form keeps omega . tau <= 0 (docstring of cubesat_env.control.bdot).

    inertia_weight p (default 0, the plain law): the rate is weighted by the inverse inertia
    first, omega -> W omega with W = (J_max J^-1)^p (J the principal-axis power of the body
    inertia; W = I at p = 0, the low-inertia axes weighted up to J_max / J_min at p = 1).
    Plain B-dot greedily removes kinetic energy (its torque part of dE/dt is <= 0); at p = 1
    the torque part of d|omega|^2/dt = 2 omega . J^-1 tau is <= 0 instead, in every
    saturation form, so the law spends its dipole on the rate the detumble criterion
    measures. Between 0 and 1 neither is guaranteed. Measured gains in
    docs/agents_benchmark.md ("Inertia-weighted B-dot")."""

    def __init__(self, spec: TaskConfig, gain_scale: float = 1.0, saturation: str = "scale",
                 inertia_weight: float = 0.0):
        check_bdot_params(gain_scale, saturation, inertia_weight)
        sc, o = spec.spacecraft, spec.orbit
        n = np.sqrt(MU_EARTH_M3_S2 / (WGS84_A_M + o.alt_km * 1e3) ** 3)
        j_min = float(np.linalg.eigvalsh(sc.inertia_b)[0])
        self.gain_scale, self.saturation = float(gain_scale), saturation
        self.gain = gain_scale * float(bdot_gain_optimal(n, np.radians(o.inc_deg), j_min))
        self.limit = np.asarray(sc.magnetorquers.dipole_limit_am2, dtype=np.float64)
        self.rate_scale = np.radians(spec.params["rate_scale_deg_s"])
        self.cols = obs_fields(spec, ("mag_b", "omega_bi_b"))
        self.inertia_weight = float(inertia_weight)
        lam, vec = np.linalg.eigh(np.asarray(sc.inertia_b, dtype=np.float64))
        #: (3, 3) rate weight (J_max J^-1)^p, symmetric; None at p = 0 (the plain law)
        self.rate_weight = (None if self.inertia_weight == 0.0 else
                            (vec * (lam[-1] / lam) ** self.inertia_weight) @ vec.T)

    def predict(self, obs, state=None, episode_start=None, deterministic=True
                ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        c = self.cols
        omega, mag = obs[..., c["omega_bi_b"]] * self.rate_scale, obs[..., c["mag_b"]] * MAG_SCALE_T
        if self.rate_weight is not None:
            omega = omega @ self.rate_weight  # symmetric: (W omega) row-wise
        if self.saturation == "sign":
            return np.sign(np.cross(omega, mag)).astype(np.float32), state
        m = bdot_rate(omega, mag, self.gain, max_dipole_am2=self.limit,
                      saturation=self.saturation)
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

    def __init__(self, spec: TaskConfig, wn_rad_s: float = 0.08, zeta: float = 0.9,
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
        self.cols = obs_fields(spec, ("q_br", "omega_br_b", "omega_ri_b", "wheel_rate"))

    def predict(self, obs, state=None, episode_start=None, deterministic=True
                ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        return self._command(obs, 0.0).astype(np.float32), state

    def _command(self, obs: np.ndarray, tau_ff: np.ndarray | float) -> np.ndarray:
        """Wheel commands (..., W) of the PD on the observation obs (its fields q_br,
        omega_br_b, omega_ri_b and wheel_rate, by the declared layout) with the extra body
        feed-forward torque tau_ff (..., 3) [N m] added."""
        c = self.cols
        wheel = obs[..., c["wheel_rate"]] * self.w_max
        friction = self.coulomb * np.tanh(wheel / np.maximum(self.eps, 1e-12)) + (
            self.viscous * wheel)
        q_err = obs[..., c["q_br"]]
        sign = np.where(q_err[..., :1] >= 0, 1.0, -1.0)
        w_err = obs[..., c["omega_br_b"]] * self.rate_scale
        w_ref = obs[..., c["omega_ri_b"]] * self.rate_scale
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
        u = wheel_torque_from_body_torque(tau + tau_ff, self.axes) + friction
        return _fraction_of_limit(u, self.u_max)


class GroundTrackPD(QuaternionPDAgent):
    """Ground-target tracking on CubeSat/GroundTarget-v0: the QuaternionPDAgent law (slew-rate
    limit, gyroscopic feed-forward omega x (J omega + h_w) with the wheels' momentum, the
    tracking term -J (omega_err x omega_ref), friction compensation) on the pointing part of
    the observation, plus the reference acceleration fed forward, J alpha_ref_b (the
    observation's alpha_ri in body axes): together the tracking feed-forward
    J (alpha_ref_b - omega_err x omega_ref_b) of ``cubesat_env.control.pd`` (PD_FF_TRACKING),
    so the loop follows the pass's rate (up to ~0.9 deg/s) and acceleration without lag.
    The default gains are QuaternionPDAgent's."""

    def __init__(self, spec: TaskConfig, wn_rad_s: float = 0.08, zeta: float = 0.9,
                 max_rate_deg_s: float = 0.8):
        if spec.task != "ground_target":
            raise ValueError(f"GroundTrackPD acts on the ground_target task, not {spec.task!r}")
        super().__init__(spec, wn_rad_s, zeta, max_rate_deg_s)
        self.n_w = self.axes.shape[0]
        self.alpha_scale = self.rate_scale / ALPHA_TIME_S
        self.alpha_cols = obs_fields(spec, ("alpha_ri_b",))["alpha_ri_b"]

    def predict(self, obs, state=None, episode_start=None, deterministic=True
                ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        alpha_b = obs[..., self.alpha_cols] * self.alpha_scale
        tau_ff = (self.inertia @ alpha_b[..., None])[..., 0]
        return self._command(obs, tau_ff).astype(np.float32), state


#: the saturation forms of the mode manager's detumble B-dot (``control.bdot_rate``'s)
MODE_BDOT_SATURATIONS = ("scale", "clip")


class ModeManagerAgent:
    """The classical flight software on the mission task: the mode manager of
    ``cubesat_env.control.modes`` (detumble -> sun acquisition -> pointing, thresholds with
    hysteresis and dwell) choosing, per spacecraft, between
      detumble: rate-form B-dot on the coils (the BDotAgent law), wheels idle;
      sun acquisition: sun-pointing PD of body +z on the wheels from the observed Sun vector
        (rate damping only in eclipse), coils dumping wheel momentum;
      pointing: the QuaternionPDAgent law on the wheels, coils dumping wheel momentum.
    The mode state lives in this agent, one row per batch row, and restarts at detumble where
    ``episode_start`` is true (SB3's predict signature). ``modes`` holds the last modes.
    bdot_gain_scale, bdot_saturation: the detumble mode's B-dot gain (a multiple of the
    optimal gain) and saturation form ("scale" or "clip", BDotAgent's); the defaults are the
    energy-optimal law."""

    def __init__(self, spec: TaskConfig, dump_gain_1_s: float = 0.01,
                 omega_detumbled_deg_s: float = 0.5, omega_tumbling_deg_s: float = 2.0,
                 sun_acquired_deg: float = 10.0, dwell_s: float = 60.0,
                 bdot_gain_scale: float = 1.0, bdot_saturation: str = "scale"):
        if spec.task != "mission":
            raise ValueError(f"ModeManagerAgent acts on the mission task, not {spec.task!r}")
        check_bdot_params(bdot_gain_scale, bdot_saturation, saturations=MODE_BDOT_SATURATIONS,
                          prefix="bdot_")
        self.bdot_saturation = bdot_saturation
        sc, o = spec.spacecraft, spec.orbit
        self.pd = QuaternionPDAgent(spec)
        n = np.sqrt(MU_EARTH_M3_S2 / (WGS84_A_M + o.alt_km * 1e3) ** 3)
        j_min = float(np.linalg.eigvalsh(sc.inertia_b)[0])
        self.bdot_gain = float(bdot_gain_scale) * float(bdot_gain_optimal(n, np.radians(o.inc_deg),
                                                                          j_min))
        self.m_max = np.asarray(sc.magnetorquers.dipole_limit_am2, dtype=np.float64)
        self.n_w = self.pd.axes.shape[0]
        self.rate_scale = np.radians(spec.params["rate_scale_deg_s"])
        self.dt = spec.control_period_s
        self.dump_gain = float(dump_gain_1_s)
        self.thresholds = dict(omega_detumbled_rad_s=np.radians(omega_detumbled_deg_s),
                               omega_tumbling_rad_s=np.radians(omega_tumbling_deg_s),
                               sun_acquired_rad=np.radians(sun_acquired_deg), dwell_s=dwell_s)
        self._mode_state: np.ndarray | None = None
        self.modes = np.zeros(0, dtype=np.int64)
        self.cols = obs_fields(spec, ("omega_br_b", "omega_ri_b", "wheel_rate", "mag_b",
                                      "sun_hat_b", "sun_fraction"))

    def predict(self, obs, state=None, episode_start=None, deterministic=True
                ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        batch = obs.reshape(-1, obs.shape[-1])
        rows = batch.shape[0]
        if self._mode_state is None or self._mode_state.shape[0] != rows:
            self._mode_state = make_mode_state(rows)
        if episode_start is not None:
            restart = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (rows,))
            self._mode_state[restart] = make_mode_state(int(restart.sum()))
        c = self.cols
        omega = (batch[:, c["omega_br_b"]] + batch[:, c["omega_ri_b"]]) * self.rate_scale
        mag_b = batch[:, c["mag_b"]] * MAG_SCALE_T
        sun_b = batch[:, c["sun_hat_b"]]
        sun_b = sun_b / np.linalg.norm(sun_b, axis=1, keepdims=True)  # float32 obs -> unit
        sun_visible = batch[:, c["sun_fraction"]][:, 0] > 0.5
        sun_err = np.arccos(np.clip(sun_b[:, 2], -1.0, 1.0))
        self.modes = mode_manager_step(self._mode_state, self.dt, np.linalg.norm(omega, axis=1),
                                       sun_err, sun_visible, np.ones(rows, dtype=bool),
                                       **self.thresholds)
        # pointing wheels (the PD law, reading its own fields of the observation)
        wheels, _ = self.pd.predict(batch)
        wheels = np.asarray(wheels, dtype=np.float64)
        # sun acquisition wheels
        tau, _ = sun_acquisition_torque(sun_b, omega, self.pd.kp, self.pd.kd, (0.0, 0.0, 1.0),
                                        sun_visible, self.pd.max_rate)
        sun_wheels = _fraction_of_limit(wheel_torque_from_body_torque(tau, self.pd.axes),
                                        self.pd.u_max)
        # coils: B-dot while detumbling, momentum dumping otherwise
        dipole = bdot_rate(omega, mag_b, self.bdot_gain, max_dipole_am2=self.m_max,
                           saturation=self.bdot_saturation)
        h_w = (batch[:, c["wheel_rate"]] * self.pd.w_max * self.pd.js) @ self.pd.axes
        dump = momentum_dump(mag_b, h_w, self.dump_gain, max_dipole_am2=self.m_max)
        det = (self.modes == MODE_DETUMBLE)[:, None]
        acq = (self.modes == MODE_SUN_ACQUISITION)[:, None]
        wheel_cmd = np.where(det, 0.0, np.where(acq, sun_wheels, wheels))
        coil_cmd = np.where(det, dipole, dump) / self.m_max
        action = np.concatenate([wheel_cmd, coil_cmd], axis=1).astype(np.float32)
        return action.reshape(obs.shape[:-1] + (action.shape[-1],)), state
