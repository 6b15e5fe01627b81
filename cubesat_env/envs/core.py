"""BatchCore: the arrays of N lanes of one task and the Python side of reset and step.

Every front end (the single env, the native vector env, the SB3 adapter) owns one BatchCore and
calls :meth:`BatchCore.step` once per control period: a single compiled kernel call for all
lanes (:mod:`cubesat_env.envs.pipeline`). Resets are per lane and happen in Python (rarely).

Seeding: lane k reset with seed s draws everything from ``numpy.random.SeedSequence(s)``: the
initial state from a numpy Generator, the sensor noise from xoshiro streams seeded from it. So a
single env reset with seed s + k reproduces lane k of a vector env reset with seed s.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from numba.core import types

from .. import orbit
from .. import simulator as S
from .._jit_notice import compile_notice
from .._packed import pack
from .._records import make_record
from ..actuators.magnetorquers import MagnetorquerParams
from ..constants import WGS84_A_M
from ..control.target_roll import star_tracker_clear_roll
from ..control.targets import TARGET_GROUND, TARGETS, ground_site_k, sample_ground_target
from ..ephemeris import sun_position_i
from ..estimation._common import WORK_ROWS
from ..estimation.mekf import star_tracker_covariance_b
from ..rng import seed_states, stream_states
from ..rotations import prv_to_quat, quat_mul, quat_normalize
from ..sensors import (
    FineSunConfig,
    GyroConfig,
    MagnetometerConfig,
    StarTrackerConfig,
    fine_sun_params,
    fine_sun_state,
    gyro_params,
    gyro_reset_lanes,
    gyro_state,
    magnetometer_params,
    magnetometer_state,
    star_tracker_params,
    star_tracker_state,
)
from ..sensors import reset_lanes as reset_sensor_lanes
from . import curriculum, error_terms, power_faults
from . import kernels as K
from . import pipeline as P
from .options import check_orbit, check_reset_options
from .records import STREAM_GYRO, DetumbleArrays, PointingArrays, n_streams
from .spec import TARGET_KIND_CODES, TaskConfig


def _random_unit(gen: np.random.Generator, shape=()) -> np.ndarray:
    v = gen.normal(size=(*shape, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


#: From this many lanes on, the step spreads lanes over the cores (numba prange).
PARALLEL_MIN_LANES = 64

#: Observation bound: every observation is normalised (O(1)); the bound only excludes the
#: impossible (gyros saturate at a few hundred deg/s, i.e. obs of a few hundred at most).
OBS_BOUND = 1.0e4

#: Attributes of a BatchCore that are not per-lane state: the spec and its derived sizes and
#: flags, the models and task parameters shared by every lane, the nominal noise copies, the
#: compiled entry point and its packed table, and views rebuilt from other arrays.
_NOT_LANE_STATE = frozenset({
    "spec", "n", "parallel", "is_mission", "is_pointing", "is_ground", "n_wheels", "n_heads",
    "act_dim", "obs_dim", "obs_kernel_dim", "n_features", "n_last_action", "models", "tp",
    "np_random", "n_failed", "_noise0", "_info", "_ground_cols", "_entry", "_args",
    "_packed_args", "_record", "episode_return", "episode_steps",
    "_reset_kernels_loaded"}) | power_faults.SHARED
#: Per-lane state with one row per star-tracker head (row k H + h: head h of lane k).
_HEAD_MAJOR = frozenset({"st_p", "st_s", "st_out", "st_valid", "st_cov"})
#: Derived, never copied or pickled: the compiled entry point (a closure), the packed table
#: of raw addresses into this core's arrays (:mod:`cubesat_env._packed`), views of other
#: arrays, and the models (rebuilt from the spec: read-only shared constants, whose numba
#: type a copy must keep, or the kernel would compile again for the copy).
_TRANSIENT = ("_entry", "_args", "_packed_args", "_record", "episode_return", "episode_steps",
              "models")
#: The format tag of a lane snapshot (:meth:`BatchCore.get_lane_state`).
SNAPSHOT_FORMAT = "cubesat_env.lane_state/1"


def _check_obs_layout(spec: TaskConfig, obs_dim: int) -> None:
    """The declared layout (``spec.obs_layout``) tiles the observation the core builds."""
    stop = max((sl.stop for sl in spec.obs_layout.values()), default=0)
    if stop != obs_dim:
        raise RuntimeError(f"task {spec.task!r}: the declared observation layout has {stop} "
                           f"columns, the core builds {obs_dim} (cubesat_env.tasks)")


class BatchCore:
    """N lanes of one task (``spec.task``: a name of :data:`cubesat_env.tasks.TASKS`)."""

    _reset_kernels_loaded = False  # set on the first reset (which loads or compiles them)

    def __init__(self, spec: TaskConfig, n: int, parallel: bool | None = None):
        if n < 1:
            raise ValueError(f"number of lanes must be >= 1, got {n}")
        self.spec, self.n = spec, n
        self.parallel = n >= PARALLEL_MIN_LANES if parallel is None else bool(parallel)
        sc = spec.spacecraft
        # the mission task is the pointing task with magnetorquers and a tumbling start
        self.is_mission = spec.task == "mission"
        self.is_pointing = spec.task in ("pointing", "mission", "ground_target")
        # the ground target is the pointing task tracking a site (kernels.KIND_GROUND)
        self.is_ground = spec.task == "ground_target"
        wheels = sc.wheels
        n_w = wheels.axes_b.shape[0] if wheels is not None else 0
        self.n_wheels = n_w
        axes = np.asarray(wheels.axes_b) if wheels is not None else np.zeros((0, 3))
        js = np.asarray(wheels.inertia_kgm2) if wheels is not None else np.zeros(0)
        self.params = S.make_params(n, sc.inertia_b, axes, js, sc.mass_kg, sc.facets,
                                    sc.residual_dipole_am2,
                                    eddy_k_m4_ohm=sc.eddy_current_k_m4_ohm)
        self.models = self._env_models()
        z = np.zeros
        self.state = S.SimState(z(n), z(n), z((n, 3)), z((n, 3)), np.full(n, sc.mass_kg),
                                np.tile([1.0, 0, 0, 0], (n, 1)), z((n, 3)), z((n, n_w)),
                                z((n, 3)), z((n, 3)), np.full(n, -np.inf))
        self.out = S.make_env_outputs(n)
        self.np_random: list[np.random.Generator | None] = [None] * n
        self.gyro_p = gyro_params(sc.sensors.get("gyro", GyroConfig(enabled=False)), n)
        self.gyro_s = gyro_state(self.gyro_p, seed_states(0, n))
        self.gyro_out, self.gyro_valid = z((n, 3)), np.zeros(n, dtype=np.bool_)
        # MEKF (observation_source "estimate")
        self.q_hat, self.beta_hat = np.tile([1.0, 0, 0, 0], (n, 1)), z((n, 3))
        self.p_hat = np.tile(np.eye(6), (n, 1, 1))
        self.est_work = z((n, WORK_ROWS, 6))
        n_heads = 1
        if self.is_pointing:
            self.rw = wheels.params(n, inertia_b=sc.inertia_b, dt_max_s=spec.physics_dt_s)
            self.wheel_u_net, self.wheel_u_motor = z((n, n_w)), z((n, n_w))
            self.tsat = np.zeros((n, n_w), dtype=np.bool_)
            self.ssat = np.zeros((n, n_w), dtype=np.bool_)
            # star tracker heads: row k H + h of the head arrays is head h of lane k
            heads = sc.sensors.get("star_tracker", StarTrackerConfig(enabled=False))
            heads = tuple(heads) if isinstance(heads, (tuple, list)) else (heads,)
            n_heads = len(heads)
            self.n_heads = n_heads
            self.st_p = star_tracker_params([h for _ in range(n) for h in heads])
            self.st_s = star_tracker_state(n * n_heads)
            self.st_out = z((n * n_heads, 4))
            self.st_valid = np.zeros(n * n_heads, dtype=np.bool_)
            self.err_rad = z(n)
            if self.is_mission:
                self.mtq = sc.magnetorquers.params(n)
                k = sc.magnetorquers.n_coils
            else:  # no coils: empty arrays
                k = 0
                self.mtq = MagnetorquerParams(z((n, 0, 3)), *(z((n, 0)) for _ in range(5)))
            self.m_coil, self.current_a = z((n, k)), z((n, k))
            self.dipole_b, self.torque_b = z((n, 3)), z((n, 3))
            self.act_dim = n_w + k
            # the kernel's columns, then the error features (envs/error_terms.py) if enabled
            self.obs_kernel_dim = 10 + n_w + (10 if self.is_mission else 0) + (
                K.GROUND_OBS if self.is_ground else 0)
            self.n_features = (error_terms.N_FEATURES
                               if spec.params.get("obs_error_features", False) else 0)
            # the previous action after them (task key obs_last_action, pointing): written from
            # the task state the commands stage keeps (kernels.T_PREV_ACTION)
            self.n_last_action = self.act_dim if spec.params.get("obs_last_action", False) else 0
            self.obs_dim = self.obs_kernel_dim + self.n_features + self.n_last_action
            # ground target: the site's geodetic latitude, longitude [rad] and height [m]
            if self.is_ground:
                self.site_lla = z((n, 3))
            self.fs_p = fine_sun_params(sc.sensors.get("fine_sun", FineSunConfig(enabled=False)),
                                        n)
            self.fs_s = fine_sun_state(n)
            self.fs_out, self.fs_valid = z((n, 5)), np.zeros(n, dtype=np.bool_)
            self.st_cov = np.array([star_tracker_covariance_b(h.dcm_sb, h.sigma_cross_rad,
                                                              h.sigma_roll_rad)
                                    for _ in range(n) for h in heads])
        else:
            self.mtq = sc.magnetorquers.params(n)
            k = sc.magnetorquers.n_coils
            self.m_coil, self.current_a = z((n, k)), z((n, k))
            self.dipole_b, self.torque_b = z((n, 3)), z((n, 3))
            self.act_dim, self.obs_dim = k, 9
            self.obs_kernel_dim, self.n_features, self.n_last_action = 9, 0, 0
        # the power fields after everything else (task.power.observe: envs/power_faults.py)
        self.n_power_obs = power_faults.n_obs_fields(spec)
        self.obs_dim += self.n_power_obs
        _check_obs_layout(spec, self.obs_dim)
        self.mtm_p = magnetometer_params(
            sc.sensors.get("magnetometer", MagnetometerConfig(enabled=False)), n)
        self.mtm_s = magnetometer_state(n)
        self.mtm_out, self.mtm_valid = z((n, 3)), np.zeros(n, dtype=np.bool_)
        self.rng = np.zeros((n, n_streams(n_heads), 4), dtype=np.uint64)
        # the attitude handed to the flight software at reset (true attitude x a 1-deg error)
        self.q_start = np.tile([1.0, 0, 0, 0], (n, 1))
        self.power_w = z(n)
        self.task = z((n, K.TASK_SIZE))
        self.tp = self._task_params()
        # obs_raw: what the kernels write; obs: the observation (the same array without
        # error features and power fields)
        self.obs_raw = z((n, self.obs_kernel_dim), dtype=np.float32)
        self.obs = (z((n, self.obs_dim), dtype=np.float32) if self.obs_dim > self.obs_kernel_dim
                    else self.obs_raw)
        self.reward = z(n)
        self.log_error = z(n)  # the log-error reward term of the last step (pointing tasks)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self.truncated = np.zeros(n, dtype=np.bool_)
        self.terms = z((n, 3))
        self.ok = np.ones(n, dtype=np.bool_)
        self.stats = z((n, 2))  # episode return, episode steps (written by the kernels)
        self.inf = z((n, K.info_size(spec.task, n_w)))  # info rows (kernels.I_*)
        self.n_failed = 0  # lanes whose physics went non-finite in the last step
        self._info = self._info_layout()
        self._nominal_noise()
        power_faults.init(self)
        self._derived()

    def obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) (obs_dim,) float32 of the observation space: +-OBS_BOUND, the power
        fields [0, 1] (state of charge) and [0, OBS_BOUND] (generated power)."""
        low = np.full(self.obs_dim, -OBS_BOUND, dtype=np.float32)
        high = np.full(self.obs_dim, OBS_BOUND, dtype=np.float32)
        if self.n_power_obs:
            lay = self.spec.obs_layout
            low[lay["battery_soc"]], high[lay["battery_soc"]] = 0.0, 1.0
            low[lay["solar_power"]] = 0.0
        return low, high

    def _env_models(self) -> S.EnvModels:
        """The model selection of the spec (its field-model coefficients are the module's
        read-only arrays, shared by every core)."""
        m = self.spec.models
        return S.env_models(m["gravity"], m["magnetic"], m["shadow"], m["atmosphere"],
                            m["disturbances"])

    def _derived(self) -> None:
        """The views, the arrays record and the lazily built entry point (after __init__ and
        after a copy)."""
        self.episode_return, self.episode_steps = self.stats[:, 0], self.stats[:, 1]
        self._record = self._make_record()
        self._entry = None

    # ---------------------------------------------------------------------------- copies
    def __getstate__(self) -> dict[str, Any]:
        """State for pickle and copy.deepcopy: every array, without the compiled entry point
        and the packed table (raw addresses into *these* arrays: a copy repacks its own)."""
        d = self.__dict__.copy()
        for name in _TRANSIENT:
            d.pop(name, None)
        return d

    def __setstate__(self, d: dict[str, Any]) -> None:
        """Restore from :meth:`__getstate__`. Every array is made owned, writeable and
        aligned (unpickling may hand out read-only views of a buffer, e.g. pickle protocol 5
        out of band), keeping arrays that were one object one object."""
        memo: dict[int, Any] = {}
        self.__dict__.update({k: _owned(v, memo) for k, v in d.items()})
        self.models = self._env_models()
        self._derived()

    # ---------------------------------------------------------------------------- snapshots
    def _lane_arrays(self) -> list[tuple[str, np.ndarray, int]]:
        """(name, array, rows per lane) of every per-lane state array: every attribute not in
        _NOT_LANE_STATE, NamedTuples flattened to ``attr.field``; lane k owns rows
        k r .. (k + 1) r - 1 of the leading axis."""
        out = []
        for name, v in self.__dict__.items():
            if name in _NOT_LANE_STATE or v is None:  # None: a stage that is off
                continue
            rows = self.n_heads if name in _HEAD_MAJOR else 1
            if isinstance(v, np.ndarray):
                leaves = [(name, v)]
            elif isinstance(v, tuple) and hasattr(v, "_fields"):
                leaves = [(f"{name}.{f}", a) for f, a in zip(v._fields, v)]
            else:
                raise TypeError(f"BatchCore.{name}: {type(v).__name__} is neither a per-lane "
                                "array nor declared shared (_NOT_LANE_STATE)")
            for key, a in leaves:
                if not isinstance(a, np.ndarray) or a.ndim == 0 or a.shape[0] != self.n * rows:
                    raise TypeError(f"BatchCore.{key}: expected an array with {self.n * rows} "
                                    f"rows, got {getattr(a, 'shape', type(a).__name__)}")
                out.append((key, a, rows))
        return out

    def get_lane_state(self, k: int) -> dict[str, Any]:
        """Snapshot of lane k: plain numpy arrays and dicts (picklable, independent of this
        core). It holds every per-lane array (the physical state, the sensors' clocks, held
        readings and biases, the xoshiro noise streams, the MEKF, the task's timers and
        targets, the domain-randomised parameters, the observation, reward and info rows)
        and the state of the lane's numpy Generator (the draws at its next reset).
        :meth:`set_lane_state` restores it into any lane of a core of the same task, spec and
        shape, and the lane continues bit-identically."""
        k = self._lane_index(k)
        gen = self.np_random[k]
        arrays = {key: a[k * r:(k + 1) * r].copy() for key, a, r in self._lane_arrays()}
        return {"format": SNAPSHOT_FORMAT, "task": self.spec.task, "arrays": arrays,
                "np_random": None if gen is None else gen.bit_generator.state}

    def set_lane_state(self, k: int, snap: dict[str, Any]) -> None:
        """Restore lane k from :meth:`get_lane_state` (of this or another core with the same
        task and shapes). Written in place (the packed table stays valid); ValueError naming
        the key if the snapshot does not fit, and then nothing is changed."""
        k = self._lane_index(k)
        if not isinstance(snap, dict) or snap.get("format") != SNAPSHOT_FORMAT:
            raise ValueError(f"set_state: not a lane snapshot (format {SNAPSHOT_FORMAT!r})")
        if snap.get("task") != self.spec.task:
            raise ValueError(f"set_state: snapshot of task {snap.get('task')!r}, this env is "
                             f"{self.spec.task!r}")
        arrays = snap.get("arrays")
        lane = self._lane_arrays()
        want = {key for key, _, _ in lane}
        if not isinstance(arrays, dict) or set(arrays) != want:
            got = set(arrays) if isinstance(arrays, dict) else set()
            raise ValueError(f"set_state: snapshot arrays do not match this env: missing "
                             f"{sorted(want - got)}, unknown {sorted(got - want)}")
        new = []
        for key, a, r in lane:
            v = np.asarray(arrays[key])
            if v.shape != (r,) + a.shape[1:] or not np.can_cast(v.dtype, a.dtype, "same_kind"):
                raise ValueError(f"set_state: snapshot {key} has shape {v.shape} and dtype "
                                 f"{v.dtype}; this env needs {(r,) + a.shape[1:]} {a.dtype}")
            new.append((a[k * r:(k + 1) * r], v))
        state = snap.get("np_random")
        gen = None
        if state is not None:
            try:
                bitgen = getattr(np.random, state["bit_generator"])()
                bitgen.state = state
            except (AttributeError, KeyError, TypeError, ValueError) as e:
                raise ValueError(f"set_state: snapshot np_random is not a numpy bit generator "
                                 f"state ({e})") from None
            gen = np.random.Generator(bitgen)
        for dst, v in new:
            dst[...] = v
        self.np_random[k] = gen
        self.n_failed = int(np.count_nonzero(~self.ok))

    def set_curriculum(self, changes: dict[str, Any]) -> dict[str, Any]:
        """Change initial-condition ranges, domain randomisation or fault probabilities
        (:mod:`.curriculum`); they take effect at each lane's next reset. ConfigError naming
        the key, and then nothing changes. Returns every curriculum key's value now."""
        self.spec = curriculum.apply(self.spec, changes)
        self.fault_cfg = self.spec.spacecraft.faults
        return curriculum.current(self.spec)

    def _lane_index(self, k: Any) -> int:
        if not isinstance(k, (int, np.integer)) or not 0 <= k < self.n:
            raise ValueError(f"lane index must be an int in [0, {self.n}), got {k!r}")
        return int(k)

    @property
    def variant(self) -> str:
        """Which step kernel runs: "parallel" (lanes spread over the cores) or "serial"."""
        return "parallel" if self.parallel else "serial"

    # ---------------------------------------------------------------------------- set-up
    def _task_params(self) -> np.ndarray:
        s, p = self.spec, self.spec.params
        tp = np.zeros(K.TP_SIZE)
        tp[K.TP_DT], tp[K.TP_NSUB] = s.physics_dt_s, s.n_substeps
        tp[K.TP_PERIOD], tp[K.TP_MAX_T] = s.control_period_s, s.max_episode_s
        if self.is_pointing:
            tp[K.TP_SUCCESS] = np.radians(p["success_error_deg"])
        else:
            tp[K.TP_SUCCESS] = np.radians(p["success_rate_deg_s"])
        tp[K.TP_DWELL] = p["success_dwell_s"]
        tp[K.TP_FAIL_RATE] = np.radians(p["failure_rate_deg_s"])
        w = s.reward_weights  # the task's reward terms (cubesat_env.tasks): state, effort, terminal
        tp[K.TP_W_STATE], tp[K.TP_EFFORT], tp[K.TP_W_TERMINAL] = (w["state"], w["effort"],
                                                                  w["terminal"])
        tp[K.TP_W_ACTION_CHANGE] = w.get("action_change", 0.0)  # the pointing family's
        tp[K.TP_RATE_SCALE] = np.radians(p["rate_scale_deg_s"])
        tp[K.TP_SAT_FAIL] = p.get("failure_wheel_saturated_s", np.inf)
        tp[K.TP_END_ON_SUCCESS] = 1.0 if s.task_def.end_on_success else 0.0
        if self.is_ground:
            tp[K.TP_MIN_ELEV] = np.radians(p["min_elevation_deg"])
            tp[K.TP_HIDDEN_W] = p["hidden_error_weight"]
        tp[K.TP_SOURCE] = {"sensors": K.SRC_SENSORS, "truth": K.SRC_TRUTH,
                           "estimate": K.SRC_ESTIMATE}[s.observation_source]
        return tp

    # ---------------------------------------------------------------------------- reset
    def reset_lanes(self, lanes: np.ndarray, seeds: list[int | None],
                    options: dict[str, Any] | list[dict[str, Any] | None] | None = None) -> None:
        """Reset the given lanes; seeds[i] (or None: continue the lane's generator).

        options: the reset options of every lane (a dict) or one per lane (a list). All are
        validated (:func:`.options.check_reset_options`) before anything changes: a ValueError
        leaves every lane and its generator as it was."""
        if not self._reset_kernels_loaded:  # the first reset loads or compiles its kernels
            self._reset_kernels_loaded = True
            with compile_notice(f"the {self.spec.task} reset kernels"):
                return self.reset_lanes(lanes, seeds, options)
        lanes = np.asarray(lanes, dtype=np.int64)
        if isinstance(options, list):
            if len(options) != lanes.size:
                raise ValueError(f"reset options: {len(options)} option dicts for "
                                 f"{lanes.size} lanes")
            opts = [check_reset_options(self.spec, x) for x in options]
        else:
            opts = [check_reset_options(self.spec, options)] * lanes.size
        gens = [np.random.default_rng(np.random.SeedSequence(seed))
                if seed is not None or self.np_random[lane] is None else self.np_random[lane]
                for lane, seed in zip(lanes, seeds)]
        for gen, o in zip(gens, opts):
            if ("r_i" in o) != ("v_i" in o):  # the orbit with the drawn partner, on a copy
                _, r, v, _ = self._draw_orbit(copy.deepcopy(gen))
                check_orbit(o.get("r_i", r), o.get("v_i", v),
                            "r_i with the drawn v_i" if "r_i" in o else "v_i with the drawn r_i")
        for lane, gen, o in zip(lanes, gens, opts):
            self.np_random[lane] = gen
            self._init_lane(int(lane), gen, o)
        S.sim_reset_env_lanes(self.state, self.params, self.models, self.out, lanes)
        self._first_samples(lanes)
        power_faults.after_reset(self, lanes)

    def _draw_orbit(self, gen: np.random.Generator) -> tuple[int, np.ndarray, np.ndarray, float]:
        """The first draws of a reset: (noise stream seed, r_i [m], v_i [m/s], epoch [JD])."""
        o = self.spec.orbit
        stream_seed = int(gen.integers(2**63))
        raan = gen.uniform(0, 360) if o.randomize_raan else o.raan_deg
        nu = gen.uniform(0, 360) if o.randomize_anomaly else o.true_anom_deg
        r, v = orbit.elements_to_state(WGS84_A_M + o.alt_km * 1e3, o.ecc, np.radians(o.inc_deg),
                                       np.radians(raan), np.radians(o.argp_deg), np.radians(nu))
        return stream_seed, r, v, o.epoch_jd_utc + gen.uniform(0, o.epoch_spread_days)

    def _init_lane(self, k: int, gen: np.random.Generator, options: dict[str, Any]) -> None:
        """Draw and set lane k's initial state; options: validated (check_reset_options)."""
        spec, p = self.spec, self.spec.params
        st = self.state
        stream_seed, r, v, epoch = self._draw_orbit(gen)
        self.rng[k] = stream_states(stream_seed, self.rng.shape[1])
        st.epoch_jd_utc[k] = float(options.get("epoch_jd_utc", epoch))
        st.r_i[k] = options.get("r_i", r)
        st.v_i[k] = options.get("v_i", v)
        st.t_s[k] = 0.0
        st.mass_kg[k] = spec.spacecraft.mass_kg
        self.task[k] = 0.0
        start = spec.task_def.start  # the task's initial-state sampler (cubesat_env.tasks)
        if spec.task_def.targets:
            kind = options.get("target", spec.targets[int(gen.integers(len(spec.targets)))])
            # its control.targets code
            self.task[k, K.T_KIND] = TARGET_GROUND if kind == "ground" else TARGETS[kind]
            q_ri = quat_normalize(gen.normal(size=4))
            if (kind == "inertial" and "q_ri" not in options
                    and p.get("target_roll", "random") == "star_tracker_clear"):
                q_ri = self._clear_roll(k, q_ri)  # no random draws: the stream is unchanged
            self.task[k, K.T_Q_REF:K.T_Q_REF + 4] = options.get("q_ri", q_ri)
            if self.is_ground:
                self._draw_site(k, gen, st.r_i[k], st.v_i[k], st.epoch_jd_utc[k], options)
            # the sun target needs this episode's Sun (the environment, evaluated after the
            # attitude is drawn, computes the same value at t = 0)
            st.sun_i[k] = sun_position_i(st.epoch_jd_utc[k])
            K.update_targets(np.array([k]), st, self.task)
            q_ri = self.task[k, K.T_Q_REF:K.T_Q_REF + 4]
            if start == "tumbling":
                q0, w0 = self._tumbling_start(k, gen)
            else:  # near_target
                angle = np.radians(gen.uniform(0, p["initial_error_max_deg"]))
                dq = prv_to_quat(_random_unit(gen) * angle)
                q0 = quat_mul(q_ri, dq)
                w0 = _random_unit(gen) * np.radians(gen.uniform(0, p["initial_rate_max_deg_s"]))
            wheel0 = gen.uniform(-1, 1, self.n_wheels) * p["initial_wheel_fraction"] * np.asarray(
                self.rw.max_speed_rad_s[k])
        else:
            q0, w0 = self._tumbling_start(k, gen)
            wheel0 = np.zeros(self.n_wheels)
        self._randomize_lane(k, gen)
        st.q_bi[k] = options["q_bi"] if "q_bi" in options else quat_normalize(q0)
        # initial knowledge: the deployer's (detumble) or the ground's (pointing, every
        # tracker head blinded at t = 0) attitude, 1 deg (1 sigma) per axis off the truth
        self.q_start[k] = quat_mul(st.q_bi[k], prv_to_quat(gen.normal(size=3) * np.radians(1.0)))
        st.omega_bi_b[k] = options.get("omega_bi_b", w0)
        st.wheel_rate[k] = options.get("wheel_rate_rad_s", wheel0)
        self.stats[k] = 0.0
        self.ok[k] = True
        power_faults.reset_lane(self, k, gen)  # the last draws: faults

    def _clear_roll(self, k: int, q_ri: np.ndarray) -> np.ndarray:
        """Lane k's drawn inertial target q_ri (4,) turned about body +z until a star-tracker
        head is clear over the episode (``task.target_roll: "star_tracker_clear"``,
        :mod:`cubesat_env.control.target_roll`); unchanged when one already is or the
        spacecraft has no enabled head."""
        p, h = self.st_p, self.n_heads
        rows = [k * h + j for j in range(h) if p.enabled[k * h + j]]
        if not rows:
            return q_ri
        fov = p.fov_half_angle_rad[rows]
        cones = np.stack([np.maximum(p.sun_exclusion_rad[rows], fov),
                          np.maximum(p.moon_exclusion_rad[rows], fov),
                          np.maximum(p.earth_exclusion_rad[rows], fov)], axis=1)
        st = self.state
        q, _ = star_tracker_clear_roll(q_ri, st.r_i[k], st.v_i[k], float(st.epoch_jd_utc[k]),
                                       self.spec.max_episode_s, p.dcm_sb[rows], cones)
        return q

    def _draw_site(self, k: int, gen: np.random.Generator, r_i: np.ndarray, v_i: np.ndarray,
                   epoch_jd: float, options: dict[str, Any]) -> None:
        """Lane k's ground site: drawn under the ground track so that a pass peaks at
        t ~ U(pass_time_min_s, pass_time_max_s) (``control.targets.sample_ground_target``),
        or the ``site_lla`` option; its ECEF position, up and the body axes into the task
        state."""
        p = self.spec.params
        lat, lon, alt, _, _ = sample_ground_target(
            gen, r_i, v_i, epoch_jd, (p["pass_time_min_s"], p["pass_time_max_s"]),
            (p["peak_elevation_min_deg"], p["peak_elevation_max_deg"]), p["site_alt_m"])
        if "site_lla" in options:
            lat, lon, alt = options["site_lla"]
        self.site_lla[k] = lat, lon, alt
        ground_site_k(lat, lon, alt, self.task[k, K.T_SITE_E:K.T_SITE_E + 3],
                      self.task[k, K.T_SITE_UP:K.T_SITE_UP + 3])
        self.task[k, K.T_AXIS_B:K.T_AXIS_B + 3] = p["instrument_axis_b"]
        self.task[k, K.T_SECONDARY_B:K.T_SECONDARY_B + 3] = p["secondary_axis_b"]

    def _tumbling_start(self, k: int, gen: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(q_bi, omega_bi_b) after separation: any attitude, a rate of magnitude
        U(initial_rate_min_deg_s, initial_rate_max_deg_s) about a random axis; coils off."""
        p = self.spec.params
        q0 = quat_normalize(gen.normal(size=4))
        rate = gen.uniform(p["initial_rate_min_deg_s"], p["initial_rate_max_deg_s"])
        self.m_coil[k] = 0.0
        return q0, _random_unit(gen) * np.radians(rate)

    def _randomize_lane(self, k: int, gen: np.random.Generator) -> None:
        """Domain randomisation of lane k (task keys randomize_*_fraction; 0 = nominal).

        Inertia: each principal moment scaled by U(1 - f, 1 + f) in the nominal principal axes,
        redrawn until the triangle inequality holds. Sensor noise: every noise standard
        deviation of the gyro, magnetometer and star tracker scaled by U(1 - f, 1 + f) per
        sensor (the MEKF keeps its nominal star-tracker covariance: a mismatched filter, as in
        flight)."""
        p, sc = self.spec.params, self.spec.spacecraft
        f_j = p["randomize_inertia_fraction"]
        if f_j > 0:
            vals, vecs = np.linalg.eigh(sc.inertia_b)
            while True:
                m = vals * gen.uniform(1 - f_j, 1 + f_j, 3)
                s = np.sort(m)
                if s[0] + s[1] >= s[2]:
                    break
            self.params.inertia_b[k] = (vecs * m) @ vecs.T
        f_n = p["randomize_sensor_noise_fraction"]
        if f_n > 0:
            for arr, value, rows in self._nominal_noise():
                sl = slice(k * rows, (k + 1) * rows)  # one factor per sensor (per head)
                f = gen.uniform(1 - f_n, 1 + f_n, rows)
                arr[sl] = value[sl] * f.reshape((rows,) + (1,) * (value.ndim - 1))

    def _nominal_noise(self) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """(array, nominal copy, rows per lane) of every sensor noise parameter."""
        if not hasattr(self, "_noise0"):
            arrays = [(self.gyro_p.sigma_v_rad_per_sqrt_s, 1),
                      (self.gyro_p.sigma_u_rad_per_s_sqrt_s, 1)]
            if self.is_pointing:
                h = self.n_heads
                arrays += [(self.st_p.sigma_cross_rad, h), (self.st_p.sigma_roll_rad, h),
                           (self.mtm_p.noise_std_t, 1), (self.fs_p.noise_std_rad, 1)]
            else:
                arrays += [(self.mtm_p.noise_std_t, 1)]
            self._noise0 = [(a, a.copy(), rows) for a, rows in arrays]
        return self._noise0

    def _first_samples(self, lanes: np.ndarray) -> None:
        """Sensor states, first readings at t = 0 and the first observation of the lanes."""
        idx = np.asarray(lanes, dtype=np.int64)
        # turn-on biases, from the gyro's stream
        gyro_reset_lanes(self.gyro_p, self.gyro_s, self.rng[:, STREAM_GYRO], idx)
        reset_sensor_lanes(self.mtm_s, idx)
        if self.is_pointing:
            h = self.n_heads
            reset_sensor_lanes(self.st_s, (idx[:, None] * h + np.arange(h)).ravel())
            reset_sensor_lanes(self.fs_s, idx)
        P.first_samples(lanes, self._record)  # the task's first-samples stage
        self._error_terms(idx)

    # ---------------------------------------------------------------------------- step
    def _make_record(self) -> DetumbleArrays | PointingArrays:
        """The arrays record of this task (:mod:`.records`) over this core's arrays (fixed,
        updated in place), every field checked (RecordError naming a misfit field)."""
        cls = P.pipeline_of(self.spec.task).record  # the task's declaration (pipeline.py)
        # the kernels write the observation's kernel columns (obs_raw; the error features
        # follow in Python, _error_terms)
        return make_record(cls, {"N": self.n}, **{f: getattr(self, "obs_raw" if f == "obs" else f)
                                                  for f in cls._fields})

    def _compiled_step(self):
        """The step kernel's compiled entry point and its packed arguments.

        The ~90-130 arrays after the action travel as one int64 table
        (:func:`cubesat_env._packed.pack`; the tuple packed is kept here, so every array stays
        alive, and none is ever reallocated), and the entry point of the compiled overload is
        called directly, skipping numba's per-call type dispatch: at N = 1 unboxing the arrays
        one by one cost as much as the physics.
        """
        serial, parallel = P.step_kernels(self._record)  # the task's pipeline
        kernel = parallel if self.parallel else serial
        self._packed_args = self._record
        table, layout = pack(self._packed_args)
        sig = (kernel.typeof_pyval(np.zeros((self.n, self.act_dim))), kernel.typeof_pyval(table),
               types.literal(layout))
        if sig not in kernel.overloads:  # from numba's disk cache, or compiled (announced)
            with compile_notice(f"the {self.spec.task} step kernel ({self.variant})"):
                kernel.compile(sig)
        return kernel.overloads[sig].entry_point, (table, layout)

    def step(self, action: np.ndarray) -> None:
        """One control period for every lane; fills obs, reward, terminated, truncated, the
        episode statistics and the info rows.

        action (N, A) C-contiguous float64 of the right shape (checked by the front end);
        ValueError, with every lane left as it was, if any value is not finite. A lane whose
        physics goes non-finite does not raise: it is terminated as a failure
        (:meth:`_numerical_failure`; ``n_failed`` counts them) and the others are untouched."""
        if self._entry is None:
            self._entry, self._args = self._compiled_step()
        power_faults.before_step(self)  # idempotent: a refused action below changes nothing
        bad = self._entry(action, *self._args)
        if bad < 0:
            raise ValueError("action must be finite (values in [-1, 1]; larger are clipped), "
                             f"got {action}")
        self.n_failed = bad
        if bad:
            self._numerical_failure()
        if self.is_pointing:
            self._error_terms(None)
        power_faults.after_step(self)

    def _error_terms(self, lanes: np.ndarray | None) -> None:
        """The error-shaping terms (:mod:`.error_terms`) of the given lanes (None: all, after
        a step: the log-error term joins the reward and the episode return; at a reset it is
        0) and the observation's error features."""
        if not self.is_pointing:
            return
        p = self.spec.params
        if lanes is None:
            w = self.spec.reward_weights.get("log_error", 0.0)  # task.reward.log_error
            if w != 0.0:  # weight 0: log_error stays 0; a lane with non-finite physics: 0
                error_terms.add_log_error_k(self.err_rad, self.ok,
                                            -w * self.spec.control_period_s / 10.0,
                                            p["reward_log_error_floor_deg"], self.log_error,
                                            self.reward, self.stats)
        else:
            self.log_error[lanes] = 0.0
        kd, sl = self.obs_kernel_dim, slice(None) if lanes is None else lanes
        if self.n_features and lanes is None:  # after a step: every lane, one compiled pass
            error_terms.observation_with_features_k(
                self.obs_raw, np.float32(p["obs_attitude_error_gain"]),
                np.float32(p["obs_rate_error_gain_s_deg"] * p["rate_scale_deg_s"]), self.obs)
        elif self.n_features:
            raw = self.obs_raw[sl]
            feats = np.empty((raw.shape[0], self.n_features), dtype=np.float32)
            error_terms.error_features(raw, p["obs_attitude_error_gain"],
                                       p["obs_rate_error_gain_s_deg"], p["rate_scale_deg_s"],
                                       feats)
            self.obs[sl, :kd] = raw
            self.obs[sl, kd:kd + self.n_features] = feats
        if self.n_last_action:  # the previous clipped action (zero after a reset)
            if not self.n_features:
                self.obs[sl, :kd] = self.obs_raw[sl]
            i = kd + self.n_features
            self.obs[sl, i:i + self.n_last_action] = self.task[
                sl, K.T_PREV_ACTION:K.T_PREV_ACTION + self.n_last_action]

    def _numerical_failure(self) -> None:
        """Lanes whose physics went non-finite this step (``ok`` False): the kernel kept their
        state at its last finite value, terminated their episode as a failure (terminal -1,
        no state term); their observation is made finite here (NaN -> 0, clipped to
        +-OBS_BOUND) so that nothing non-finite reaches a learner. The other lanes are not
        touched. :meth:`info` flags them (``numerical_failure``)."""
        for k in np.flatnonzero(~self.ok):
            np.clip(np.nan_to_num(self.obs_raw[k], nan=0.0), -OBS_BOUND, OBS_BOUND,
                    out=self.obs_raw[k])

    def failure_message(self, k: int) -> str:
        """Why lane k's episode ended on a numerical failure (the ``info`` message)."""
        return (f"numerical failure: the physics produced a non-finite state at t = "
                f"{self.state.t_s[k]:.6g} s (the state was kept at its last finite value and "
                "the episode ended as a failure)")

    def _info_layout(self) -> tuple:
        """Slices and indices of the info row (kernels.I_*), resolved once per core (a module
        attribute lookup per key would cost more than the copy of the row)."""
        nw, w0 = self.n_wheels, K.I_P_WHEEL
        est = self.spec.observation_source == "estimate"
        sl = slice
        if self.is_pointing:
            vectors = (("wheel_rate_rad_s", sl(w0, w0 + nw)), ("q_ri", sl(K.I_Q_RI, K.I_Q_RI + 4)))
            if est:
                vectors += (("est_att_3sigma_deg", sl(K.I_EST_3SIG, K.I_EST_3SIG + 3)),
                            ("est_bias_rad_s", sl(K.I_EST_BIAS, K.I_EST_BIAS + 3)))
            if self.is_mission:
                vectors += (("dipole_b_am2", sl(w0 + 3 * nw, w0 + 3 * nw + 3)),)
        else:
            vectors = (("wheel_rate_rad_s", sl(K.I_D_WHEEL, K.I_D_WHEEL + nw)),
                       ("dipole_b_am2", sl(K.I_DIPOLE, K.I_DIPOLE + 3)))
        if self.is_ground:
            g0 = w0 + 3 * nw
            self._ground_cols = (g0, g0 + 1, g0 + 2, g0 + 3)
        task_cols = ((K.I_ATT_ERR, K.I_ST_VALID, K.I_EST_ERR) if self.is_pointing
                     else (K.I_MTM_VALID, K.I_EST_RATE_ERR, -1))
        return (sl(K.I_Q, K.I_Q + 4), sl(K.I_W, K.I_W + 3), sl(K.I_R, K.I_R + 3),
                sl(K.I_MAG_B, K.I_MAG_B + 3), sl(K.I_SUN_B, K.I_SUN_B + 3), vectors, est,
                K.I_T, K.I_RATE, K.I_SUN_FRACTION, K.I_TERMS, K.I_SUCCESS, K.I_POWER, *task_cols)

    def info(self, k: int) -> dict[str, Any]:
        """The true state and diagnostics of lane k (what `info` carries); built from the
        lane's info row (kernels.I_*): one copy, its arrays are views of that copy."""
        (sl_q, sl_w, sl_r, sl_mag, sl_sun, vectors, est, i_t, i_rate, i_sun, i_terms, i_ok,
         i_power, i_a, i_b, i_c) = self._info
        row = self.inf[k].copy()
        v = row.tolist()
        d = {
            "t_s": v[i_t],
            "q_bi": row[sl_q],
            "omega_bi_b": row[sl_w],
            "rate_deg_s": v[i_rate],
            "r_i": row[sl_r],
            "mag_b_t": row[sl_mag],
            "sun_hat_b": row[sl_sun],
            "sun_fraction": v[i_sun],
            "reward_terms": {"state": v[i_terms], "effort": v[i_terms + 1],
                             "terminal": v[i_terms + 2]},
            "success": v[i_ok] > 0.5,
            "power_w": v[i_power],
        }
        for name, s in vectors:
            d[name] = row[s]
        if self.is_ground:
            i_el, i_vis, i_rng, i_tca = self._ground_cols
            d["elevation_deg"] = v[i_el]
            d["target_visible"] = v[i_vis] > 0.5
            d["range_m"] = v[i_rng]
            d["t_closest_s"] = v[i_tca]
            lla = self.site_lla[k]
            d["site_lat_lon_deg_alt_m"] = np.array([np.degrees(lla[0]), np.degrees(lla[1]),
                                                    lla[2]])
        if self.is_pointing:
            d["reward_terms"]["log_error"] = float(self.log_error[k])
            d["reward_terms"]["action_change"] = float(self.task[k, K.T_ACTION_CHANGE_TERM])
            d["att_err_deg"] = v[i_a]  # I_ATT_ERR, I_ST_VALID, I_EST_ERR
            d["target"] = TARGET_KIND_CODES[int(self.task[k, K.T_KIND])]
            d["wheel_torque_saturated"] = self.tsat[k].copy()  # = the row's flags, as bool
            d["wheel_speed_saturated"] = self.ssat[k].copy()
            n_fix = int(v[i_b])
            d["star_tracker_valid"] = n_fix > 0
            d["star_tracker_fixes"] = n_fix
            if est:
                d["est_att_err_deg"] = v[i_c]
        else:
            d["magnetometer_valid"] = v[i_a] > 0.5  # I_MTM_VALID, I_EST_RATE_ERR
            if est:
                d["est_rate_err_deg_s"] = v[i_b]
        power_faults.info_lane(self, k, d)
        if self.n_failed and not self.ok[k]:
            d["numerical_failure"] = True
            d["numerical_failure_msg"] = self.failure_message(k)
        return d

    def info_batch(self) -> dict[str, Any]:
        """:meth:`info` of every lane at once, batched as gymnasium's vector envs do: each key
        holds an array with the lanes first (nested dicts batched alike) and ``_key`` its mask
        (all True: every lane reports every key). One copy of the info rows; the arrays are
        views of it (a few microseconds at 1024 lanes)."""
        (sl_q, sl_w, sl_r, sl_mag, sl_sun, vectors, est, i_t, i_rate, i_sun, i_terms, i_ok,
         i_power, i_a, i_b, i_c) = self._info
        rows = self.inf.copy()
        d: dict[str, Any] = {
            "t_s": rows[:, i_t],
            "q_bi": rows[:, sl_q],
            "omega_bi_b": rows[:, sl_w],
            "rate_deg_s": rows[:, i_rate],
            "r_i": rows[:, sl_r],
            "mag_b_t": rows[:, sl_mag],
            "sun_hat_b": rows[:, sl_sun],
            "sun_fraction": rows[:, i_sun],
            "reward_terms": {"state": rows[:, i_terms], "effort": rows[:, i_terms + 1],
                             "terminal": rows[:, i_terms + 2]},
            "success": rows[:, i_ok] > 0.5,
            "power_w": rows[:, i_power],
        }
        for name, s in vectors:
            d[name] = rows[:, s]
        if self.is_ground:
            i_el, i_vis, i_rng, i_tca = self._ground_cols
            d["elevation_deg"] = rows[:, i_el]
            d["target_visible"] = rows[:, i_vis] > 0.5
            d["range_m"] = rows[:, i_rng]
            d["t_closest_s"] = rows[:, i_tca]
            lla = self.site_lla
            d["site_lat_lon_deg_alt_m"] = np.column_stack([np.degrees(lla[:, 0]),
                                                           np.degrees(lla[:, 1]), lla[:, 2]])
        if self.is_pointing:
            d["reward_terms"]["log_error"] = self.log_error.copy()
            d["reward_terms"]["action_change"] = self.task[:, K.T_ACTION_CHANGE_TERM].copy()
            d["att_err_deg"] = rows[:, i_a]
            d["target"] = np.array(TARGET_KIND_CODES, dtype=object)[
                self.task[:, K.T_KIND].astype(np.int64)]
            d["wheel_torque_saturated"] = self.tsat.copy()
            d["wheel_speed_saturated"] = self.ssat.copy()
            d["star_tracker_valid"] = rows[:, i_b] > 0.5
            d["star_tracker_fixes"] = rows[:, i_b].astype(np.int64)
            if est:
                d["est_att_err_deg"] = rows[:, i_c]
        else:
            d["magnetometer_valid"] = rows[:, i_a] > 0.5
            if est:
                d["est_rate_err_deg_s"] = rows[:, i_b]
        power_faults.info_batch(self, d)
        ones = np.ones(self.n, dtype=np.bool_)
        for key in list(d):
            if isinstance(d[key], dict):
                d[key].update({"_" + k: ones for k in list(d[key])})
            d["_" + key] = ones
        return d

class OwnsArrays:
    """Mixin of the front ends: after unpickling, every array attribute is owned and
    writeable (pickle protocol 5 may hand out read-only views of its buffers)."""

    def __setstate__(self, d: dict[str, Any]) -> None:
        memo: dict[int, Any] = {}
        self.__dict__.update({k: _owned(v, memo) for k, v in d.items()})


def _owned(x: Any, memo: dict[int, Any]) -> Any:
    """x with every array (in tuples, NamedTuples and lists) owned, writeable, aligned and C
    contiguous: arrays already so are kept, others copied; memo (id -> result) keeps one
    object one object."""
    if id(x) in memo:
        return memo[id(x)]
    if isinstance(x, np.ndarray):
        ok = x.flags.owndata and x.flags.writeable and x.flags.aligned and x.flags.c_contiguous
        y = x if ok else np.array(x, order="C", copy=True)
    elif isinstance(x, tuple) and hasattr(x, "_fields"):
        y = type(x)(*(_owned(v, memo) for v in x))
    elif isinstance(x, (tuple, list)):
        y = type(x)(_owned(v, memo) for v in x)
    else:
        return x
    memo[id(x)] = y
    return y

