#!/usr/bin/env python
"""The same 3U CubeSat in cubesat_env and in Basilisk: agreement over one orbit, and speed.

Spacecraft ``configs/spacecraft/3U.yaml`` (locked inertia with products of inertia, three
orthogonal wheels, Js = 5e-6 kg m^2) on ``configs/orbits/leo_500.yaml`` (elements as written, no
randomisation), point-mass gravity with the same mu, no disturbances (but in (d)), no friction,
no saturation, RK4 at dt = 0.1 s in both.

Scenarios, one orbit each (initial tumble about 6 deg/s, wheels at 400, -250, 150 rad/s):
  (a) torque-free;
  (b) commanded wheel motor torques amp * (1, 0.8, 0.6) * cos(2 pi t / (60, 90, 130 s)),
      amp = 0.03 mN m (limit 1 mN m; wheel speeds stay within [-320, 460] rad/s, limit 650),
      sampled at the start of each 0.1 s step and held over it (zero-order hold) in both;
  (c) the profile of (b) held per 1 s control period, written from Python between
      ``ExecuteSimulation`` calls as an RL environment must;
  (b*) as (b) with amp = 0.1 mN m: the wheels drive the body to 0.8 rad/s and the motion is
      chaotic, so no two correct integrators agree after an orbit (shown by "cond" below);
  (d) gravity gradient on (Basilisk's ``GravityGradientEffector``; ours
      ``disturbances=["gravity_gradient"]``, evaluated in every RK4 stage), four wheels in a
      pyramid (``pyramid_axes()``, Js = 5e-6 kg m^2, at 400, -250, 150, 300 rad/s) and the
      commanded torques amp * (1, 0.8, 0.6, -0.7) * cos(2 pi t / (60, 90, 130, 75 s)) held per
      0.1 s step.
Reported: maxima over the orbit (sampled every 1 s) of the attitude difference (angle of the
error quaternion) [rad], the rate difference |omega_ours - omega_bsk| [rad/s], the wheel-speed
difference relative to the largest wheel speed [-], the position difference [m], and "cond":
the attitude difference between our run and our own run with the initial rates perturbed by
1e-12 rad/s, i.e. how far roundoff-level differences grow in that scenario.

Model mapping. Basilisk's BalancedWheels effector adds no mass properties to the hub (bsk
2.12); its back-substitution is (I_hub - sum Js g g^T) omega_dot = -omega x (I_hub omega +
sum Js Omega g) - sum u g, Omega_dot = u / Js - g . omega_dot, Omega relative to the body:
our equations with I_hub = our locked total inertia J (``--convention-checks`` also runs
I_hub = J - sum Js g g^T and the other task order, to show what those conventions cost).
Attitude: Basilisk integrates MRPs sigma_BN (shadow set at |sigma| > 1), we integrate q_bi;
[BN] = dcm_bi is checked numerically at start-up. Gravity: Basilisk's Earth with mu set to
ours. Task order in one Basilisk tick: command writer, spacecraft (integrates [t - dt, t]),
wheel effector (latches the command for [t, t + dt]): a zero-order hold identical to ours. In
(c) the wheel effector runs before the spacecraft, so the command written before
``ExecuteSimulation`` applies from the first step of the period.

Speed (same process, same run, ratios): Basilisk one orbit in one ``ExecuteSimulation`` call;
Basilisk stepped from Python once per 1 s control period (command write, ConfigureStopTime,
ExecuteSimulation, state read); our ``sim_propagate`` in one call; our ``sim_step`` called from
Python per 0.1 s; ``gym.make("CubeSat/Pointing-v0")`` stepping at its control period (full
environment, sensors, MEKF: more work than the Basilisk set-up); ``BatchCore.step`` at N = 1
and N = 1024 per spacecraft.

Skips with a message and exit status 0 when Basilisk (``pip install bsk``) is not importable.

    python bench/bench_basilisk.py [--quick] [--json PATH] [--convention-checks]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

try:
    from Basilisk.architecture import messaging, sysModel
    from Basilisk.simulation import (
        GravityGradientEffector,
        reactionWheelStateEffector,
        spacecraft,
    )
    from Basilisk.utilities import RigidBodyKinematics as rbk
    from Basilisk.utilities import SimulationBaseClass, macros, simIncludeGravBody, simIncludeRW

    BSK_ERROR = None
except Exception as exc:  # ImportError, or a broken binary wheel
    BSK_ERROR = exc

import cubesat_env  # noqa: F401  (registers the env ids)
from cubesat_env import dynamics as D
from cubesat_env import simulator as S
from cubesat_env.actuators.wheels import pyramid_axes
from cubesat_env.constants import MU_EARTH_M3_S2, WGS84_A_M
from cubesat_env.envs.spec import resolve
from cubesat_env.orbit import elements_to_state, orbital_period
from cubesat_env.rotations import quat_to_dcm

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import add_json_option, emit, progress_printer  # noqa: E402  (bench/ helper)

DT_S = 0.1
RECORD_S = 1.0
Q0_BI = np.array([0.8, 0.3, -0.4, 0.33]) / np.linalg.norm([0.8, 0.3, -0.4, 0.33])
OMEGA0_BI_B = np.deg2rad([3.0, -2.0, 5.0])  # rad/s
WHEEL0_RAD_S = np.array([400.0, -250.0, 150.0])
TORQUE_SHAPE = np.array([1.0, 0.8, 0.6])  # per-wheel amplitude, times torque_amp_nm
TORQUE_PERIOD_S = np.array([60.0, 90.0, 130.0])
TORQUE_AMP_NM = 3.0e-5  # scenario (b): wheel speeds stay in [-320, 460] rad/s (limit 650)
CHAOTIC_AMP_NM = 1.0e-4  # scenario (b*): the body is driven to 0.8 rad/s; chaotic
PERTURB_RAD_S = 1.0e-12  # conditioning: our own run with omega0 + this on each axis
PYRAMID_WHEEL0_RAD_S = np.array([400.0, -250.0, 150.0, 300.0])
PYRAMID_TORQUE_SHAPE = np.array([1.0, 0.8, 0.6, -0.7])
PYRAMID_TORQUE_PERIOD_S = np.array([60.0, 90.0, 130.0, 75.0])


class Scenario:
    """The shared physical set-up: 3U spacecraft, leo_500 orbit, initial state, step count,
    and the wheel-torque profile amplitude torque_amp_nm [N m] (0: torque-free); pyramid: four
    wheels in a pyramid instead of the 3U's three; gravity_gradient: that torque on."""

    def __init__(self, orbits: float = 1.0, torque_amp_nm: float = 0.0,
                 omega0_bi_b=OMEGA0_BI_B, pyramid: bool = False,
                 gravity_gradient: bool = False):
        self.torque_amp_nm = float(torque_amp_nm)
        self.omega0_bi_b = np.asarray(omega0_bi_b, dtype=np.float64)
        self.orbits, self.pyramid, self.gravity_gradient = orbits, pyramid, gravity_gradient
        spec = resolve("pointing", spacecraft="3U", orbit="leo_500")
        sc, orb = spec.spacecraft, spec.orbit
        self.inertia_b = np.asarray(sc.inertia_b, dtype=np.float64)
        if pyramid:
            self.axes_b = pyramid_axes()
            self.wheel0_rad_s = PYRAMID_WHEEL0_RAD_S
            self.torque_shape, self.torque_period_s = PYRAMID_TORQUE_SHAPE, PYRAMID_TORQUE_PERIOD_S
        else:
            self.axes_b = np.asarray(sc.wheels.axes_b, dtype=np.float64)
            self.wheel0_rad_s = WHEEL0_RAD_S
            self.torque_shape, self.torque_period_s = TORQUE_SHAPE, TORQUE_PERIOD_S
        self.n_wheels = self.axes_b.shape[0]
        js = np.asarray(sc.wheels.inertia_kgm2, float)  # the 3U's wheels (all alike)
        self.js = (np.full(self.n_wheels, float(js.flat[0])) if pyramid
                   else np.broadcast_to(js, (self.n_wheels,)).copy())
        self.mass_kg = float(sc.mass_kg)
        self.facets = sc.facets
        a = WGS84_A_M + orb.alt_km * 1e3
        r, v = elements_to_state(a, orb.ecc, np.deg2rad(orb.inc_deg), np.deg2rad(orb.raan_deg),
                                 np.deg2rad(orb.argp_deg), np.deg2rad(orb.true_anom_deg),
                                 MU_EARTH_M3_S2)
        self.r0_i, self.v0_i = np.asarray(r, float), np.asarray(v, float)
        self.epoch_jd_utc = orb.epoch_jd_utc
        self.period_s = float(orbital_period(a, MU_EARTH_M3_S2))
        self.n_steps = int(round(orbits * self.period_s / RECORD_S)) * int(round(RECORD_S / DT_S))
        self.t_end_s = self.n_steps * DT_S

    def torque(self, t_s: float) -> np.ndarray:
        """Commanded motor torque (W,) [N m] at t_s [s]: amp * shape * cos(2 pi t / period)
        (zero-mean wheel-speed swing; sampled at the start of a hold and held by the caller)."""
        return self.torque_amp_nm * self.torque_shape * np.cos(
            2.0 * np.pi * t_s / self.torque_period_s)

    def perturbed(self, d_omega_rad_s: float) -> Scenario:
        """The same scenario with every initial rate component moved by d_omega_rad_s."""
        return Scenario(self.orbits, self.torque_amp_nm, self.omega0_bi_b + d_omega_rad_s,
                        self.pyramid, self.gravity_gradient)


# ------------------------------------------------------------------------------------------
# our side
# ------------------------------------------------------------------------------------------


def ours_setup(sc: Scenario, n: int = 1):
    state = S.make_state(sc.epoch_jd_utc, np.tile(sc.r0_i, (n, 1)), np.tile(sc.v0_i, (n, 1)),
                         sc.mass_kg, Q0_BI, sc.omega0_bi_b, sc.wheel0_rad_s)
    params = S.make_params(n, sc.inertia_b, sc.axes_b, sc.js, sc.mass_kg, sc.facets,
                           (0.0, 0.0, 0.0))
    models = S.env_models(gravity="point_mass", magnetic="dipole", shadow="none",
                          atmosphere="none",
                          disturbances=["gravity_gradient"] if sc.gravity_gradient else "none")
    out = S.make_env_outputs(n)
    S.sim_reset_env(state, params, models, out)
    return state, params, models, out


def _snap(state) -> np.ndarray:
    return np.concatenate([state.q_bi[0], state.omega_bi_b[0], state.wheel_rate[0],
                           state.r_i[0]])


def ours_run(sc: Scenario, hold_s: float | None) -> np.ndarray:
    """Trajectory (K + 1, 10 + W) [q, omega, wheel, r] every RECORD_S; hold_s None: no torque
    (one sim_propagate call per record), else sc.torque held over hold_s (0.1 or 1.0 s)."""
    state, params, models, out = ours_setup(sc)
    z3, u = np.zeros((1, 3)), np.zeros((1, sc.n_wheels))
    mdot, ok = np.zeros(1), np.ones(1, dtype=np.bool_)
    rec = [_snap(state)]
    per_rec = int(round(RECORD_S / DT_S))
    for k in range(sc.n_steps):
        if hold_s is None:
            if k % per_rec == 0:
                S.sim_propagate(state, params, models, z3, u, z3, mdot, DT_S, D.RK4, per_rec,
                                out, ok)
            else:
                continue
        else:
            t_hold = math.floor(k * DT_S / hold_s + 1e-9) * hold_s
            u[0] = sc.torque(t_hold)
            S.sim_step(state, params, models, z3, u, z3, mdot, DT_S, D.RK4, out, ok)
            if (k + 1) % per_rec:
                continue
        if not ok[0]:
            raise RuntimeError("our propagation went non-finite")
        rec.append(_snap(state))
    return np.array(rec)


# ------------------------------------------------------------------------------------------
# Basilisk side
# ------------------------------------------------------------------------------------------


def quat_to_mrp(q: np.ndarray) -> np.ndarray:
    """MRP sigma (3,) of a scalar-first quaternion, |sigma| <= 1."""
    q = q if q[0] >= 0 else -q
    return q[1:] / (1.0 + q[0])


def mrp_to_quat(s: np.ndarray) -> np.ndarray:
    """Scalar-first quaternion (..., 4) of MRPs (..., 3)."""
    s2 = np.sum(s * s, axis=-1, keepdims=True)
    return np.concatenate([(1.0 - s2), 2.0 * s], axis=-1) / (1.0 + s2)


def check_attitude_convention() -> float:
    """Largest |[BN](sigma(q)) - dcm_bi(q)| over a few quaternions (Basilisk's MRP2C)."""
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(8):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        worst = max(worst, float(np.abs(np.array(rbk.MRP2C(quat_to_mrp(q)))
                                        - quat_to_dcm(q)).max()))
    return worst


if BSK_ERROR is None:
    class TorqueCommander(sysModel.SysModel):
        """Writes the profile sampled at each tick (held by the wheel effector for one step)."""

        def __init__(self, sc: Scenario):
            super().__init__()
            self.sc = sc
            self.cmdOutMsg = messaging.ArrayMotorTorqueMsg()

        def Reset(self, CurrentSimNanos):  # noqa: N802, N803 (Basilisk API)
            self.UpdateState(CurrentSimNanos)

        def UpdateState(self, CurrentSimNanos):  # noqa: N802, N803
            payload = messaging.ArrayMotorTorqueMsgPayload()
            payload.motorTorque = list(self.sc.torque(CurrentSimNanos * 1e-9))
            self.cmdOutMsg.write(payload, CurrentSimNanos, self.moduleID)


class BskSim:
    """One Basilisk simulation of the scenario: hub + balanced wheels + point-mass Earth (+ its
    gravity gradient)."""

    def __init__(self, sc: Scenario, commander: bool, rw_first: bool, record: bool,
                 hub_inertia_b: np.ndarray | None = None):
        self.sim = SimulationBaseClass.SimBaseClass()
        proc = self.sim.CreateNewProcess("dyn")
        proc.addTask(self.sim.CreateNewTask("task", macros.sec2nano(DT_S)))
        hub = spacecraft.Spacecraft()
        hub.ModelTag = "cubesat"
        hub.hub.mHub = sc.mass_kg
        hub.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
        inertia = sc.inertia_b if hub_inertia_b is None else hub_inertia_b
        hub.hub.IHubPntBc_B = inertia.tolist()
        hub.hub.r_CN_NInit = sc.r0_i.reshape(3, 1).tolist()
        hub.hub.v_CN_NInit = sc.v0_i.reshape(3, 1).tolist()
        hub.hub.sigma_BNInit = quat_to_mrp(Q0_BI).reshape(3, 1).tolist()
        hub.hub.omega_BN_BInit = sc.omega0_bi_b.reshape(3, 1).tolist()
        self.grav = simIncludeGravBody.gravBodyFactory()
        earth = self.grav.createEarth()
        earth.isCentralBody = True
        earth.mu = MU_EARTH_M3_S2
        self.grav.addBodiesTo(hub)
        self.rw_factory = simIncludeRW.rwFactory()
        for i in range(sc.axes_b.shape[0]):
            rw = self.rw_factory.create("custom", sc.axes_b[i], Js=float(sc.js[i]),
                                        useRWfriction=False, useMaxTorque=False,
                                        useMinTorque=False, RWModel=messaging.BalancedWheels)
            rw.Omega = float(sc.wheel0_rad_s[i])  # rad/s (the factory's Omega is in rpm)
            rw.Omega_max = -1.0  # no speed saturation
            rw.cViscous = 0.0
        self.rw = reactionWheelStateEffector.ReactionWheelStateEffector()
        self.rw_factory.addToSpacecraft("wheels", self.rw, hub)
        self.cmd_msg = None
        if commander:
            self.cmd = TorqueCommander(sc)
            self.cmd.ModelTag = "torque_profile"
            self.sim.AddModelToTask("task", self.cmd, 300)
            self.rw.rwMotorCmdInMsg.subscribeTo(self.cmd.cmdOutMsg)
        else:
            self.cmd_msg = messaging.ArrayMotorTorqueMsg()
            self.payload = messaging.ArrayMotorTorqueMsgPayload()
            self.payload.motorTorque = [0.0] * sc.n_wheels
            self.cmd_msg.write(self.payload)
            self.rw.rwMotorCmdInMsg.subscribeTo(self.cmd_msg)
        # higher priority runs first within a tick
        self.sim.AddModelToTask("task", hub, 200 if not rw_first else 100)
        self.sim.AddModelToTask("task", self.rw, 100 if not rw_first else 200)
        if sc.gravity_gradient:
            self.gg = GravityGradientEffector.GravityGradientEffector()
            self.gg.ModelTag = "gravity_gradient"
            self.gg.addPlanetName(earth.planetName)
            hub.addDynamicEffector(self.gg)
            self.sim.AddModelToTask("task", self.gg)
        self.hub = hub
        if record:
            self.rec_sc = hub.scStateOutMsg.recorder(macros.sec2nano(RECORD_S))
            self.rec_rw = self.rw.rwSpeedOutMsg.recorder(macros.sec2nano(RECORD_S))
            self.sim.AddModelToTask("task", self.rec_sc)
            self.sim.AddModelToTask("task", self.rec_rw)
        self.sim.InitializeSimulation()
        self.sc = sc

    def run_to(self, t_s: float) -> None:
        self.sim.ConfigureStopTime(macros.sec2nano(t_s))
        self.sim.ExecuteSimulation()

    def command(self, u: np.ndarray) -> None:
        self.payload.motorTorque = [float(x) for x in u]
        self.cmd_msg.write(self.payload)

    def snap(self) -> np.ndarray:
        st = self.hub.scStateOutMsg.read()
        w = np.array(self.rw.rwSpeedOutMsg.read().wheelSpeeds[:self.sc.n_wheels])
        return np.concatenate([mrp_to_quat(np.array(st.sigma_BN)), st.omega_BN_B, w,
                               st.r_BN_N])

    def recorded(self) -> np.ndarray:
        q = mrp_to_quat(np.asarray(self.rec_sc.sigma_BN))
        return np.concatenate([q, np.asarray(self.rec_sc.omega_BN_B),
                               np.asarray(self.rec_rw.wheelSpeeds)[:, :self.sc.n_wheels],
                               np.asarray(self.rec_sc.r_BN_N)], axis=1)


def bsk_batch(sc: Scenario, commander: bool, hub_inertia_b=None,
              rw_first: bool = False) -> tuple[np.ndarray, float]:
    """(trajectory (K + 1, 13) every RECORD_S, wall seconds of the one ExecuteSimulation)."""
    b = BskSim(sc, commander=commander, rw_first=rw_first, record=True,
               hub_inertia_b=hub_inertia_b)
    t0 = time.perf_counter()
    b.run_to(sc.t_end_s)
    return b.recorded(), time.perf_counter() - t0


def bsk_stepped(sc: Scenario, period_s: float, t_end_s: float) -> tuple[np.ndarray, float]:
    """Stepped once per period_s from Python (write command, run, read state): (trajectory
    every period, wall seconds)."""
    b = BskSim(sc, commander=False, rw_first=True, record=False)
    n = int(round(t_end_s / period_s))
    rec = [b.snap()]
    t0 = time.perf_counter()
    for k in range(n):
        b.command(sc.torque(k * period_s))
        b.run_to((k + 1) * period_s)
        rec.append(b.snap())
    return np.array(rec), time.perf_counter() - t0


# ------------------------------------------------------------------------------------------
# comparison and timing
# ------------------------------------------------------------------------------------------


def differences(ours: np.ndarray, bsk: np.ndarray) -> dict[str, float]:
    """Maxima over the samples of the differences between two (K, 10 + W) trajectories
    [q, omega, wheel rates (W), r]."""
    if ours.shape != bsk.shape:
        raise ValueError(f"trajectory shapes differ: ours {ours.shape}, Basilisk {bsk.shape}")
    w_end = ours.shape[1] - 3
    qa, qb = ours[:, :4], bsk[:, :4]
    dot = np.abs(np.sum(qa * qb, axis=1)).clip(0.0, 1.0)
    ang = 2.0 * np.arctan2(np.linalg.norm(qb[:, :1] * qa[:, 1:] - qa[:, :1] * qb[:, 1:]
                                          + np.cross(qb[:, 1:], qa[:, 1:]), axis=1), dot)
    wheel_scale = np.abs(bsk[:, 7:w_end]).max()
    return {
        "att_rad": float(ang.max()),
        "att_end_rad": float(ang[-1]),
        "rate_rad_s": float(np.linalg.norm(ours[:, 4:7] - bsk[:, 4:7], axis=1).max()),
        "wheel_rel": float(np.abs(ours[:, 7:w_end] - bsk[:, 7:w_end]).max() / wheel_scale),
        "wheel_end_rel": float(np.abs(ours[-1, 7:w_end] - bsk[-1, 7:w_end]).max()
                               / wheel_scale),
        "pos_m": float(np.linalg.norm(ours[:, w_end:] - bsk[:, w_end:], axis=1).max()),
    }


def ours_timings(sc: Scenario, quick: bool) -> dict[str, float]:
    """Wall seconds per simulated second of our front ends, and per env step."""
    import gymnasium as gym

    from cubesat_env.envs.core import BatchCore
    from cubesat_env.tasks import TASKS

    res = {}
    state, params, models, out = ours_setup(sc)
    z3, u, mdot, ok = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.ones(1, np.bool_)
    S.sim_propagate(state, params, models, z3, u, z3, mdot, DT_S, D.RK4, 10, out, ok)  # warm
    t0 = time.perf_counter()
    S.sim_propagate(state, params, models, z3, u, z3, mdot, DT_S, D.RK4, sc.n_steps, out, ok)
    res["ours_propagate_s_per_sim_s"] = (time.perf_counter() - t0) / sc.t_end_s
    n = 2000 if quick else 20000
    t0 = time.perf_counter()
    for k in range(n):
        u[0] = sc.torque(k * DT_S)
        S.sim_step(state, params, models, z3, u, z3, mdot, DT_S, D.RK4, out, ok)
    res["ours_sim_step_s_per_sim_s"] = (time.perf_counter() - t0) / (n * DT_S)
    env = gym.make(TASKS["pointing"].env_id)
    period = env.unwrapped.task_spec.control_period_s
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    env.step(a)
    n = 1000 if quick else 5000
    t0 = time.perf_counter()
    for _ in range(n):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    dt_env = (time.perf_counter() - t0) / n
    res["env_control_period_s"] = period
    res["env_s_per_step"] = dt_env
    res["env_s_per_sim_s"] = dt_env / period
    for nl in (1, 1024):
        core = BatchCore(env.unwrapped.task_spec, nl)
        core.reset_lanes(np.arange(nl), list(range(nl)))
        act = np.zeros((nl, core.act_dim))
        core.step(act)
        reps = max(3, (200 if quick else 1000) // max(1, nl // 64))
        t0 = time.perf_counter()
        for _ in range(reps):
            core.step(act)
            done = np.flatnonzero(core.terminated | core.truncated)
            if done.size:
                core.reset_lanes(done, [None] * done.size)
        res[f"core_n{nl}_s_per_sc_sim_s"] = (time.perf_counter() - t0) / reps / nl / period
    return res


def conditioning(sc: Scenario, hold_s: float | None, ours: np.ndarray) -> float:
    """Max attitude difference [rad] between our run and our own run with every initial rate
    component perturbed by PERTURB_RAD_S: how far roundoff-level differences can grow in this
    scenario (a bound on the agreement any two correct integrators can reach)."""
    return differences(ours, ours_run(sc.perturbed(PERTURB_RAD_S), hold_s))["att_rad"]


def run(quick: bool = False, convention_checks: bool = False, progress: bool = True) -> dict:
    """All figures as a dict (see the module docstring); {"skipped": reason} without bsk."""
    if BSK_ERROR is not None:
        return {"skipped": f"Basilisk not importable ({BSK_ERROR!r}); pip install bsk"}
    import Basilisk

    say = progress_printer(progress)
    conv = check_attitude_convention()
    if conv > 1e-12:
        raise RuntimeError(f"MRP/quaternion convention mismatch: |[BN] - dcm_bi| = {conv:.2e}")
    orbits = 0.1 if quick else 1.0
    sc_a = Scenario(orbits)
    sc_b = Scenario(orbits, TORQUE_AMP_NM)
    sc_x = Scenario(orbits, CHAOTIC_AMP_NM)
    res: dict = {"bsk_version": getattr(Basilisk, "__version__", "?"), "t_end_s": sc_a.t_end_s,
                 "orbit_period_s": sc_a.period_s, "dt_s": DT_S, "convention_err": conv,
                 "torque_amp_nm": TORQUE_AMP_NM, "chaotic_amp_nm": CHAOTIC_AMP_NM,
                 "perturb_rad_s": PERTURB_RAD_S}
    say(f"[basilisk] (a) torque-free tumble, {sc_a.t_end_s:.0f} s ...")
    ours_a = ours_run(sc_a, None)
    bsk_a, t_batch_a = bsk_batch(sc_a, commander=False)
    res["a"] = differences(ours_a, bsk_a) | {"cond_rad": conditioning(sc_a, None, ours_a)}
    say("[basilisk] (b) wheel-torque profile, 0.1 s hold ...")
    ours_b = ours_run(sc_b, DT_S)
    bsk_b, t_batch_b = bsk_batch(sc_b, commander=True)
    res["b"] = differences(ours_b, bsk_b) | {"cond_rad": conditioning(sc_b, DT_S, ours_b)}
    say("[basilisk] (b*) 3.3x the torque (chaotic) ...")
    ours_x = ours_run(sc_x, DT_S)
    res["b_chaotic"] = (differences(ours_x, bsk_batch(sc_x, commander=True)[0])
                        | {"cond_rad": conditioning(sc_x, DT_S, ours_x)})
    if convention_checks:
        say("[basilisk] convention checks ...")
        hub = sc_a.inertia_b - np.einsum("k,ki,kj->ij", sc_a.js, sc_a.axes_b, sc_a.axes_b)
        res["a_hub_minus_js"] = differences(ours_a, bsk_batch(sc_a, False, hub)[0])
        res["b_rw_first"] = differences(ours_b, bsk_batch(sc_b, True, rw_first=True)[0])
    say("[basilisk] (d) gravity gradient, four-wheel pyramid, wheel-torque profile ...")
    sc_d = Scenario(orbits, TORQUE_AMP_NM, pyramid=True, gravity_gradient=True)
    ours_d = ours_run(sc_d, DT_S)
    res["d"] = (differences(ours_d, bsk_batch(sc_d, commander=True)[0])
                | {"cond_rad": conditioning(sc_d, DT_S, ours_d)})
    say("[basilisk] (c) stepped from Python per 1 s period ...")
    bsk_c, t_stepped = bsk_stepped(sc_b, 1.0, sc_b.t_end_s)
    ours_c = ours_run(sc_b, 1.0)
    res["c"] = differences(ours_c, bsk_c) | {"cond_rad": conditioning(sc_b, 1.0, ours_c)}
    t05 = min(sc_b.t_end_s, 600.0)
    _, t_stepped05 = bsk_stepped(sc_b, 0.5, t05)
    res["bsk_batch_s_per_sim_s"] = t_batch_a / sc_a.t_end_s
    res["bsk_batch_cmd_s_per_sim_s"] = t_batch_b / sc_b.t_end_s
    res["bsk_stepped_1s_s_per_sim_s"] = t_stepped / sc_b.t_end_s
    res["bsk_stepped_1s_s_per_step"] = t_stepped / round(sc_b.t_end_s)
    res["bsk_stepped_05s_s_per_step"] = t_stepped05 / round(t05 / 0.5)
    say("[basilisk] our timings ...")
    res.update(ours_timings(sc_b, quick))
    return res


def report(res: dict) -> str:
    """Human-readable summary of :func:`run`'s dict."""
    if "skipped" in res:
        return f"Basilisk benchmark skipped: {res['skipped']}"
    lines = [f"Basilisk {res['bsk_version']}: 3U, leo_500, {res['t_end_s']:.0f} s "
             f"(orbit {res['orbit_period_s']:.0f} s), dt {res['dt_s']} s, RK4 both; maxima over "
             "the run, sampled every 1 s",
             f"{'scenario':<40} {'att [rad]':>9} {'rate [rad/s]':>12} {'wheel [rel]':>11} "
             f"{'pos [m]':>9} {'cond [rad]':>10}"]
    amp, amp_x = res["torque_amp_nm"] * 1e3, res["chaotic_amp_nm"] * 1e3
    names = {"a": "(a) torque-free tumble",
             "b": f"(b) wheel torques {amp:g} mN m, 0.1 s hold",
             "c": "(c) as (b), 1 s hold, stepped",
             "b_chaotic": f"(b*) wheel torques {amp_x:g} mN m (chaotic)",
             "d": "(d) gravity gradient, 4-wheel pyramid",
             "a_hub_minus_js": "(a) if I_hub = J - sum Js g g^T",
             "b_rw_first": "(b) if wheel effector runs before hub"}
    for key, name in names.items():
        if key in res:
            d = res[key]
            cond = f"{d['cond_rad']:>10.1e}" if "cond_rad" in d else f"{'':>10}"
            lines.append(f"{name:<40} {d['att_rad']:>9.1e} {d['rate_rad_s']:>12.1e} "
                         f"{d['wheel_rel']:>11.1e} {d['pos_m']:>9.1e} {cond}")
    lines.append(f"cond: our own run against our run with omega0 + {res['perturb_rad_s']:g} rad/s "
                 "per axis (how far roundoff grows)")
    b1 = res["bsk_stepped_1s_s_per_sim_s"]
    rows = [("Basilisk, one ExecuteSimulation, no commands (a)", res["bsk_batch_s_per_sim_s"]),
            ("Basilisk, one call + Python command module (b)", res["bsk_batch_cmd_s_per_sim_s"]),
            ("Basilisk stepped from Python, 1 s period", b1),
            ("ours sim_propagate, one call", res["ours_propagate_s_per_sim_s"]),
            ("ours sim_step from Python per 0.1 s", res["ours_sim_step_s_per_sim_s"]),
            (f"ours gym.make Pointing-v0 ({res['env_control_period_s']:g} s step, full env)",
             res["env_s_per_sim_s"]),
            ("ours BatchCore.step N=1 (full env)", res["core_n1_s_per_sc_sim_s"]),
            ("ours BatchCore.step N=1024, per spacecraft", res["core_n1024_s_per_sc_sim_s"])]
    lines.append(f"{'speed':<56} {'wall us/sim s':>13} {'vs Basilisk stepped':>20}")
    for name, v in rows:
        lines.append(f"{name:<56} {v * 1e6:>13,.1f} {b1 / v:>19.1f}x")
    lines.append(f"per env step: Basilisk stepped 1 s {res['bsk_stepped_1s_s_per_step'] * 1e6:,.0f}"
                 f" us, 0.5 s {res['bsk_stepped_05s_s_per_step'] * 1e6:,.0f} us; ours gym env "
                 f"{res['env_s_per_step'] * 1e6:,.1f} us "
                 f"({res['bsk_stepped_05s_s_per_step'] / res['env_s_per_step']:.1f}x at the same "
                 "0.5 s step)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="0.1 orbit and shorter timings")
    add_json_option(ap)
    ap.add_argument("--convention-checks", action="store_true",
                    help="also run (a) with the hub inertia minus the wheels' Js g g^T, and (b)\n"
                         "with the wheel effector ahead of the spacecraft in the tick")
    args = ap.parse_args(argv)
    res = run(args.quick, args.convention_checks)
    return emit(res, report, args.json)


if __name__ == "__main__":
    sys.exit(main())
