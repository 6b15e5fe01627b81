"""Reaction wheels: torque-speed envelope, friction, speed-limit guard, power, distribution.

Per wheel i (spin axis a_i, spin inertia Js_i, wheel rate w_i relative to the body) the step
kernel turns a commanded motor torque u_cmd,i [N m] (about +a_i; the body feels -u a_i) into
the net torque u_net,i that ``dynamics.attitude_step`` takes as ``wheel_torque``:

1. Envelope (Montalvo sec 4.2: the available acceleration drops to zero at the speed limit;
   a back-EMF-limited motor): a torque that increases |w| (u w > 0) is limited to
       tau_avail(|w|) = tau_max min(1, max(0, (w_max - |w|) / (w_max - w_knee)))
   (full torque up to the knee speed, linear to zero at w_max; w_knee = w_max: full torque up
   to w_max). A torque that decreases |w| (u w <= 0) is limited to tau_max.
   u_m = clip(u_cmd, envelope); ``torque_saturated`` = the command was clipped.
2. Friction tau_f = -(c_coulomb tanh(w / w_eps) + b_viscous w) (tanh: a smooth sign that
   keeps the torque continuous through w = 0; w_eps = 0 gives the discontinuous sign), then
   limited so that friction alone cannot reverse the wheel within the step:
   |tau_f| <= |w| / (g dt).
3. Speed guard: the relative wheel rate over one RK4 step obeys exactly
       w(t+dt) = w + dt (u_i / Js_i - a_i . omega_dot_mean)
   (d/dt (w_i + a_i . omega) = u_i / Js_i is constant, and RK4 integrates it exactly), with
       -a_i . omega_dot = a_i^T M^-1 (sum_j a_j u_j - v),  M = J - sum_j Js_j a_j a_j^T,
   v = tau_ext - omega x H (- J_dot omega). So w(t+dt) = w + dt (g_i u_i + e_i) with the
   self-coupled gain g_i = 1/Js_i + a_i^T M^-1 a_i and |e_i| <= beta_i, the guard band
       beta_i = sum_{j != i} |a_i^T M^-1 a_j| u_max,j + |M^-1 a_i| v_max
   (:func:`wheel_guard_parameters`; u_max,j = tau_max,j + c_j + b_j w_max,j bounds |u_net,j|,
   v_max = max_external_torque_nm + max_body_rate_rad_s |H|_max). The net torque is limited
   to |w + dt g_i u_net| <= w_max - dt beta_i (by changing the motor torque, within its
   envelope), so |w(t+dt)| <= w_max whenever the declared bounds hold. For a 3U CubeSat the
   band is ~1 rad/s^2 x dt: a small fraction of w_max. ``speed_saturated`` = the guard acted.
4. Power (electrical, per wheel): P_i = |u_m w| / eta + k_cu u_m^2 + P_idle (mechanical
   power at the step-start speed over the drive efficiency, plus winding loss, plus idle;
   braking also draws power: no regeneration). Non-negative by construction.

u_net = u_m + tau_f is the output for the dynamics.

Distribution: body torque from the motors is tau_b = -A u (A = [a_1 ... a_W], 3 x W), so the
minimum-norm wheel torques for a desired body torque are u = -A^+ tau_b (Moore-Penrose);
"min_max" adds the null-space component that minimises max_i |u_i| / u_max,i (exact for a
null space of dimension 1, e.g. a 4-wheel pyramid; Markley et al. 2010).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ._common import batch_array, field, model_code, positive_scalar, tile, unit_axes

__all__ = [
    "PYRAMID_BETA_EQUAL_AXIS_RAD",
    "PYRAMID_BETA_ISOTROPIC_RAD",
    "WHEEL_DIST_METHODS",
    "WHEEL_DIST_MIN_MAX",
    "WHEEL_DIST_MIN_NORM",
    "ReactionWheelConfig",
    "ReactionWheelOutput",
    "ReactionWheelParams",
    "nasa_standard_axes",
    "orthogonal_axes",
    "pyramid_axes",
    "reaction_wheel_batch",
    "reaction_wheel_k",
    "reaction_wheel_step",
    "wheel_available_torque_k",
    "wheel_distribution",
    "wheel_friction_torque_k",
    "wheel_guard_parameters",
    "wheel_torque_from_body_torque",
    "wheel_torque_from_body_torque_batch",
    "wheel_torque_from_body_torque_k",
]

#: Pyramid half-angle between each wheel axis and the pyramid axis for A A^T = (4/3) I
#: (equal least-squares capacity on all body axes): arccos(1/sqrt(3)) = 54.7356 deg, i.e.
#: 35.26 deg elevation above the base plane.
PYRAMID_BETA_ISOTROPIC_RAD = math.acos(1.0 / math.sqrt(3.0))
#: Half-angle for equal *maximum* torque about x, y and z: 2 sin(beta) = 4 cos(beta),
#: beta = atan(2) = 63.4349 deg, i.e. the 26.57 deg elevation (atan(1/2)) often quoted.
PYRAMID_BETA_EQUAL_AXIS_RAD = math.atan(2.0)

#: Distribution of a body torque over the wheels.
WHEEL_DIST_MIN_NORM = 0
WHEEL_DIST_MIN_MAX = 1
WHEEL_DIST_METHODS = {"min_norm": WHEEL_DIST_MIN_NORM, "min_max": WHEEL_DIST_MIN_MAX}


# ------------------------------------------------------------------------------------------
# geometry
# ------------------------------------------------------------------------------------------


def orthogonal_axes() -> NDArray[np.float64]:
    """Three wheels on the body axes x, y, z (3, 3)."""
    return np.eye(3)


def pyramid_axes(beta_rad: float = PYRAMID_BETA_ISOTROPIC_RAD) -> NDArray[np.float64]:
    """Four wheels on a pyramid about body z (4, 3): a_i = [sin b cos p_i, sin b sin p_i, cos b].

    beta_rad is the half-angle between each axis and +z (elevation above the x-y plane is
    pi/2 - beta_rad); azimuths p_i = 0, 90, 180, 270 deg. Null space: [1, -1, 1, -1].
    """
    b = float(beta_rad)
    if not 0.0 < b < 0.5 * math.pi:
        raise ValueError(f"beta_rad = {b} outside the allowed range (0, pi/2)")
    az = 0.5 * math.pi * np.arange(4)
    return np.stack([math.sin(b) * np.cos(az), math.sin(b) * np.sin(az),
                     np.full(4, math.cos(b))], axis=1)


def nasa_standard_axes() -> NDArray[np.float64]:
    """NASA standard four-wheel set (4, 3): x, y, z and a skew wheel on (1, 1, 1)/sqrt(3)."""
    return np.vstack([np.eye(3), np.full((1, 3), 1.0 / math.sqrt(3.0))])


# ------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def wheel_available_torque_k(wheel_rate, max_torque_nm, max_speed_rad_s, knee_speed_rad_s):
    """Motor torque [N m] available to *increase* |wheel_rate| (envelope of step 1)."""
    s = abs(wheel_rate)
    if s >= max_speed_rad_s:
        return 0.0
    if s <= knee_speed_rad_s:
        return max_torque_nm
    return max_torque_nm * (max_speed_rad_s - s) / (max_speed_rad_s - knee_speed_rad_s)


@njit(cache=True)
def wheel_friction_torque_k(wheel_rate, coulomb_nm, viscous_nms, omega_eps_rad_s):
    """Friction torque on the wheel [N m]: -(c tanh(w / w_eps) + b w); w_eps = 0: sign(w)."""
    if omega_eps_rad_s > 0.0:
        x = wheel_rate / omega_eps_rad_s
        # tanh(x) rounds to +-1 exactly for |x| > 19.1; skip the libm call there
        sgn = 1.0 if x > 20.0 else -1.0 if x < -20.0 else math.tanh(x)
    elif wheel_rate > 0.0:
        sgn = 1.0
    elif wheel_rate < 0.0:
        sgn = -1.0
    else:
        sgn = 0.0
    return -(coulomb_nm * sgn + viscous_nms * wheel_rate)


@njit(cache=True, inline="always")
def reaction_wheel_k(u_cmd_nm, wheel_rate, max_torque_nm, max_speed_rad_s, knee_speed_rad_s,
                     coulomb_nm, viscous_nms, omega_eps_rad_s, efficiency, winding_loss_w_nm2,
                     idle_power_w, accel_gain_rad_s2_nm, guard_band_rad_s2, dt_s, u_net_nm,
                     u_motor_nm, torque_saturated, speed_saturated):
    """One spacecraft's W wheels over one step (module docstring); returns power [W].

    u_cmd_nm, wheel_rate [rad/s] and all parameters (W,); dt_s [s]. Written (W,): u_net_nm
    (the dynamics' wheel_torque), u_motor_nm, torque_saturated, speed_saturated (bool).
    """
    power = 0.0
    for i in range(u_cmd_nm.shape[0]):
        w = wheel_rate[i]
        tmax = max_torque_nm[i]
        avail = wheel_available_torque_k(w, tmax, max_speed_rad_s[i], knee_speed_rad_s[i])
        if w > 0.0:
            m_lo, m_hi = -tmax, avail
        elif w < 0.0:
            m_lo, m_hi = -avail, tmax
        else:
            m_lo, m_hi = -tmax, tmax
        u = u_cmd_nm[i]
        um = min(max(u, m_lo), m_hi)
        torque_saturated[i] = um != u
        tf = wheel_friction_torque_k(w, coulomb_nm[i], viscous_nms[i], omega_eps_rad_s[i])
        g = accel_gain_rad_s2_nm[i]
        sat = False
        if dt_s > 0.0:
            stop = abs(w) / (g * dt_s)  # friction alone may at most stop the wheel
            if abs(tf) > stop:
                tf = -stop if w > 0.0 else stop
            w_lim = max_speed_rad_s[i] - dt_s * guard_band_rad_s2[i]
            hi = (w_lim - w) / (g * dt_s)
            lo = (-w_lim - w) / (g * dt_s)
            if um + tf > hi:
                um = max(hi - tf, m_lo)
                sat = True
            elif um + tf < lo:
                um = min(lo - tf, m_hi)
                sat = True
        speed_saturated[i] = sat
        u_motor_nm[i] = um
        u_net_nm[i] = um + tf
        power += abs(um * w) / efficiency[i] + winding_loss_w_nm2[i] * um * um + idle_power_w[i]
    return power


@njit(cache=True)
def reaction_wheel_batch(u_cmd_nm, wheel_rate, max_torque_nm, max_speed_rad_s, knee_speed_rad_s,
                         coulomb_nm, viscous_nms, omega_eps_rad_s, efficiency,
                         winding_loss_w_nm2, idle_power_w, accel_gain_rad_s2_nm,
                         guard_band_rad_s2, dt_s, u_net_nm, u_motor_nm, torque_saturated,
                         speed_saturated, power_w):
    """Batched :func:`reaction_wheel_k`: all (W,) arrays become (N, W); power_w (N,)."""
    for n in range(u_cmd_nm.shape[0]):
        power_w[n] = reaction_wheel_k(
            u_cmd_nm[n], wheel_rate[n], max_torque_nm[n], max_speed_rad_s[n],
            knee_speed_rad_s[n], coulomb_nm[n], viscous_nms[n], omega_eps_rad_s[n],
            efficiency[n], winding_loss_w_nm2[n], idle_power_w[n], accel_gain_rad_s2_nm[n],
            guard_band_rad_s2[n], dt_s, u_net_nm[n], u_motor_nm[n], torque_saturated[n],
            speed_saturated[n])


@njit(cache=True)
def wheel_torque_from_body_torque_k(torque_b, dist_w3, null_w, inv_limit_w, method, out):
    """Wheel motor torques (W,) [N m] for a desired body torque (3,) [N m].

    dist_w3 (W, 3) = -pinv(A) (:func:`wheel_distribution`), so out = dist_w3 @ torque_b is the
    minimum-norm solution of -A u = torque_b. method WHEEL_DIST_MIN_MAX adds k null_w with the
    k that minimises max_i |u_i + k n_i| inv_limit_w[i] (null_w (W,) spans the null space of
    A, zeros if there is none; inv_limit_w (W,) = 1 / u_max). Exact minimum over the convex
    piecewise-linear function: the optimum lies where a rising and a falling line meet.
    """
    nw = dist_w3.shape[0]
    for i in range(nw):
        out[i] = (dist_w3[i, 0] * torque_b[0] + dist_w3[i, 1] * torque_b[1]
                  + dist_w3[i, 2] * torque_b[2])
    if method != WHEEL_DIST_MIN_MAX:
        return
    # lines +-(c_i + s_i k) with c_i = u_i / lim_i, s_i = n_i / lim_i
    best_k = 0.0
    best_f = 0.0
    for i in range(nw):
        best_f = max(best_f, abs(out[i]) * inv_limit_w[i])
    for p in range(2 * nw):
        sp = (1.0 if p < nw else -1.0) * null_w[p % nw] * inv_limit_w[p % nw]
        cp = (1.0 if p < nw else -1.0) * out[p % nw] * inv_limit_w[p % nw]
        if sp <= 0.0:
            continue
        for q in range(2 * nw):
            sq = (1.0 if q < nw else -1.0) * null_w[q % nw] * inv_limit_w[q % nw]
            cq = (1.0 if q < nw else -1.0) * out[q % nw] * inv_limit_w[q % nw]
            if sq >= 0.0:
                continue
            k = (cq - cp) / (sp - sq)
            f = 0.0
            for i in range(nw):
                f = max(f, abs(out[i] + k * null_w[i]) * inv_limit_w[i])
            if f < best_f:
                best_f = f
                best_k = k
    for i in range(nw):
        out[i] += best_k * null_w[i]


@njit(cache=True)
def wheel_torque_from_body_torque_batch(torque_b, dist_w3, null_w, inv_limit_w, method, out):
    """Batched :func:`wheel_torque_from_body_torque_k`: torque_b (N, 3) -> out (N, W)."""
    for n in range(torque_b.shape[0]):
        wheel_torque_from_body_torque_k(torque_b[n], dist_w3, null_w, inv_limit_w, method, out[n])


# ------------------------------------------------------------------------------------------
# configuration
# ------------------------------------------------------------------------------------------


def wheel_distribution(axes_b: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(-pinv(A) (W, 3), null-space vector (W,)) of wheel axes (W, 3), A = axes_b.T.

    The null vector is unit, sign-fixed (first non-zero entry positive), or zeros when A has
    no null space. ValueError if A has rank < 3 or a null space of dimension > 1.
    """
    axes = unit_axes("axes_b", axes_b)
    a_mat = axes.T
    u_svd, s, vt = np.linalg.svd(a_mat)
    rank = int(np.sum(s > 1e-10 * s[0]))
    if rank < 3:
        raise ValueError(f"wheel axes span only {rank} dimensions; three are needed")
    nw = axes.shape[0]
    if nw - rank > 1:
        raise ValueError(f"null space of dimension {nw - rank} > 1: min_max distribution needs "
                         f"at most one redundant wheel")
    null = np.zeros(nw)
    if nw - rank == 1:
        null = vt[-1].copy()
        null[np.abs(null) < 1e-15] = 0.0
        if null[np.flatnonzero(null)[0]] < 0.0:
            null = -null
    return np.ascontiguousarray(-np.linalg.pinv(a_mat)), null


def wheel_torque_from_body_torque(
    torque_cmd_b: ArrayLike,
    axes_b: ArrayLike,
    method: int | str = "min_norm",
    max_torque_nm: ArrayLike = 1.0,
) -> NDArray[np.float64]:
    """Wheel motor torques (..., W) [N m] producing the body torque (..., 3) [N m].

    Body torque = -A u (A = axes_b.T); "min_norm": u = -A^+ tau (least |u|_2); "min_max":
    least max_i |u_i| / max_torque_nm[i] among the exact solutions (null space dim <= 1).
    The result is not clipped: compare it with max_torque_nm to see if tau is reachable.
    """
    code = model_code("method", method, WHEEL_DIST_METHODS)
    dist, null = wheel_distribution(axes_b)
    nw = dist.shape[0]
    inv_lim = 1.0 / field("max_torque_nm", max_torque_nm, nw, lo=0.0, lo_open=True)
    tau = np.asarray(torque_cmd_b, dtype=np.float64)
    if tau.shape[-1:] != (3,):
        raise ValueError(f"torque_cmd_b must have shape (..., 3), got {tau.shape}")
    flat = np.ascontiguousarray(tau.reshape(-1, 3))
    if not np.all(np.isfinite(flat)):
        raise ValueError("torque_cmd_b must be finite")
    out = np.empty((flat.shape[0], nw))
    wheel_torque_from_body_torque_batch(flat, dist, null, inv_lim, code, out)
    return out.reshape(*tau.shape[:-1], nw)


def wheel_guard_parameters(
    inertia_b: ArrayLike,
    axes_b: ArrayLike,
    inertia_kgm2: ArrayLike,
    max_net_torque_nm: ArrayLike,
    max_speed_rad_s: ArrayLike,
    max_external_torque_nm: float,
    max_body_rate_rad_s: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Self-coupled gain g (W,) [rad/s^2 per N m] and guard band beta (W,) [rad/s^2].

    inertia_b (3, 3) total locked inertia (as dynamics takes it); max_net_torque_nm (W,)
    bounds |u_net| (tau_max + c + b w_max); the external torque and body rate bounds enter v_max
    = tau_ext + w_body (|J| w_body + sum Js w_max) (gyroscopic term omega x H). See step 3 of
    the module docstring.
    """
    j = np.asarray(inertia_b, dtype=np.float64)
    if j.shape != (3, 3) or not np.all(np.isfinite(j)) or not np.allclose(j, j.T, rtol=1e-12):
        raise ValueError(f"inertia_b must be a finite symmetric (3, 3) matrix, got {j.shape}")
    axes = unit_axes("axes_b", axes_b)
    nw = axes.shape[0]
    js = field("inertia_kgm2", inertia_kgm2, nw, lo=0.0, lo_open=True)
    umax = field("max_net_torque_nm", max_net_torque_nm, nw, lo=0.0)
    wmax = field("max_speed_rad_s", max_speed_rad_s, nw, lo=0.0, lo_open=True)
    t_ext = positive_scalar("max_external_torque_nm", max_external_torque_nm, allow_zero=True)
    w_body = positive_scalar("max_body_rate_rad_s", max_body_rate_rad_s, allow_zero=True)
    m_eff = j - np.einsum("i,ij,ik->jk", js, axes, axes)
    eig = np.linalg.eigvalsh(m_eff)
    if eig[0] <= 0.0:
        raise ValueError("inertia_b - sum Js a a^T must be positive definite (wheel spin inertia "
                         "too large for the body inertia)")
    m_inv_a = np.linalg.solve(m_eff, axes.T)  # (3, W): column i = M^-1 a_i
    c = axes @ m_inv_a  # c[i, j] = a_i^T M^-1 a_j
    gain = 1.0 / js + np.diag(c)
    off = np.abs(c) - np.diag(np.diag(np.abs(c)))
    h_max = np.linalg.norm(j, 2) * w_body + float(np.sum(js * wmax))
    v_max = t_ext + w_body * h_max
    band = off @ umax + np.linalg.norm(m_inv_a, axis=0) * v_max
    return gain, band


class ReactionWheelParams(NamedTuple):
    """Batch-first parameters of N spacecraft with W wheels (kernel argument order after
    u_cmd_nm, wheel_rate); every field (N, W)."""

    max_torque_nm: NDArray[np.float64]
    max_speed_rad_s: NDArray[np.float64]
    knee_speed_rad_s: NDArray[np.float64]
    coulomb_nm: NDArray[np.float64]
    viscous_nms: NDArray[np.float64]
    omega_eps_rad_s: NDArray[np.float64]
    efficiency: NDArray[np.float64]
    winding_loss_w_nm2: NDArray[np.float64]
    idle_power_w: NDArray[np.float64]
    accel_gain_rad_s2_nm: NDArray[np.float64]
    guard_band_rad_s2: NDArray[np.float64]


@dataclass(frozen=True)
class ReactionWheelConfig:
    """W reaction wheels of one spacecraft (scalars broadcast to all wheels).

    inertia_kgm2: spin-axis inertia [kg m^2]; max_torque_nm: motor torque limit [N m];
    max_speed_rad_s: speed limit [rad/s]; knee_speed_rad_s: end of the full-torque region
    (None: = max_speed_rad_s, no envelope); coulomb_nm [N m], viscous_nms [N m s/rad],
    omega_eps_rad_s: tanh width of the Coulomb term (0: sign); efficiency in (0, 1];
    winding_loss_w_nm2 [W/(N m)^2] (R / k_t^2); idle_power_w [W] per wheel.
    """

    inertia_kgm2: ArrayLike
    max_torque_nm: ArrayLike
    max_speed_rad_s: ArrayLike
    axes_b: ArrayLike = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    knee_speed_rad_s: ArrayLike | None = None
    coulomb_nm: ArrayLike = 0.0
    viscous_nms: ArrayLike = 0.0
    omega_eps_rad_s: ArrayLike = 0.1
    efficiency: ArrayLike = 1.0
    winding_loss_w_nm2: ArrayLike = 0.0
    idle_power_w: ArrayLike = 0.0

    def __post_init__(self) -> None:
        axes = unit_axes("axes_b", self.axes_b)
        nw = axes.shape[0]
        object.__setattr__(self, "axes_b", axes)
        for name, lo, lo_open in [("inertia_kgm2", 0.0, True), ("max_torque_nm", 0.0, True),
                                  ("max_speed_rad_s", 0.0, True), ("coulomb_nm", 0.0, False),
                                  ("viscous_nms", 0.0, False), ("omega_eps_rad_s", 0.0, False),
                                  ("winding_loss_w_nm2", 0.0, False),
                                  ("idle_power_w", 0.0, False)]:
            object.__setattr__(self, name, field(name, getattr(self, name), nw, lo=lo,
                                                 lo_open=lo_open))
        object.__setattr__(self, "efficiency",
                           field("efficiency", self.efficiency, nw, lo=0.0, hi=1.0,
                                 lo_open=True))
        wmax = self.max_speed_rad_s
        knee = wmax if self.knee_speed_rad_s is None else self.knee_speed_rad_s
        knee = field("knee_speed_rad_s", knee, nw, lo=0.0)
        if np.any(knee > wmax):
            k = int(np.argmax(knee > wmax))
            raise ValueError(f"knee_speed_rad_s[{k}] = {knee[k]} outside the allowed range "
                             f"[0, max_speed_rad_s[{k}] = {wmax[k]}]")
        object.__setattr__(self, "knee_speed_rad_s", knee)

    @property
    def n_wheels(self) -> int:
        """Number of wheels W."""
        return int(np.shape(self.axes_b)[0])

    @property
    def max_net_torque_nm(self) -> NDArray[np.float64]:
        """Bound on |u_net| (W,) [N m]: tau_max + coulomb + viscous * w_max."""
        return self.max_torque_nm + self.coulomb_nm + self.viscous_nms * self.max_speed_rad_s

    def params(
        self,
        n_spacecraft: int = 1,
        inertia_b: ArrayLike | None = None,
        max_external_torque_nm: float = 1e-3,
        max_body_rate_rad_s: float = 0.5,
        dt_max_s: float | None = None,
    ) -> ReactionWheelParams:
        """Batch-first parameters for n_spacecraft copies.

        With inertia_b (3, 3) the speed guard uses the coupled gain and the guard band of
        :func:`wheel_guard_parameters` (the declared bounds on external torque [N m] and body
        rate [rad/s] make it rigorous); without it, g = 1/Js and beta = 0 (the wheel can then
        exceed w_max by about Js/J of the last speed increment). dt_max_s, if given, checks
        that dt beta < w_max.
        """
        if inertia_b is None:
            gain = 1.0 / self.inertia_kgm2
            band = np.zeros(self.n_wheels)
        else:
            gain, band = wheel_guard_parameters(inertia_b, self.axes_b, self.inertia_kgm2,
                                                self.max_net_torque_nm, self.max_speed_rad_s,
                                                max_external_torque_nm, max_body_rate_rad_s)
        if dt_max_s is not None and np.any(dt_max_s * band >= self.max_speed_rad_s):
            raise ValueError(f"dt_max_s = {dt_max_s} too long: dt * guard band reaches the "
                             f"speed limit")
        t = [self.max_torque_nm, self.max_speed_rad_s, self.knee_speed_rad_s, self.coulomb_nm,
             self.viscous_nms, self.omega_eps_rad_s, self.efficiency, self.winding_loss_w_nm2,
             self.idle_power_w, gain, band]
        return ReactionWheelParams(*(tile(np.asarray(a, dtype=np.float64), n_spacecraft)
                                     for a in t))

    def wheel_axis_b(self, n_spacecraft: int = 1) -> NDArray[np.float64]:
        """Spin axes (N, W, 3) as ``dynamics.attitude_step`` takes them."""
        return tile(self.axes_b, n_spacecraft)

    def wheel_inertia(self, n_spacecraft: int = 1) -> NDArray[np.float64]:
        """Spin inertias (N, W) [kg m^2] as ``dynamics.attitude_step`` takes them."""
        return tile(self.inertia_kgm2, n_spacecraft)


class ReactionWheelOutput(NamedTuple):
    """What :func:`reaction_wheel_step` returns (batch axis first)."""

    u_net_nm: NDArray[np.float64]  # (N, W) for dynamics.attitude_step's wheel_torque
    u_motor_nm: NDArray[np.float64]  # (N, W) motor torque after envelope and guard
    torque_saturated: NDArray[np.bool_]  # (N, W)
    speed_saturated: NDArray[np.bool_]  # (N, W)
    power_w: NDArray[np.float64]  # (N,)


def reaction_wheel_step(
    params: ReactionWheelParams, u_cmd_nm: ArrayLike, wheel_rate: ArrayLike, dt_s: float
) -> ReactionWheelOutput:
    """Validated front end of :func:`reaction_wheel_batch`.

    u_cmd_nm (N, W) commanded motor torques [N m] (any value: the envelope clips);
    wheel_rate (N, W) [rad/s] at the step start; dt_s > 0 the step the torque is held for.
    """
    n, nw = params.max_torque_nm.shape
    u = batch_array("u_cmd_nm", u_cmd_nm, (n, nw))
    w = batch_array("wheel_rate", wheel_rate, (n, nw))
    dt = positive_scalar("dt_s", dt_s)
    u_net, u_m = np.empty((n, nw)), np.empty((n, nw))
    t_sat, s_sat = np.empty((n, nw), dtype=np.bool_), np.empty((n, nw), dtype=np.bool_)
    power = np.empty(n)
    reaction_wheel_batch(u, w, *params, dt, u_net, u_m, t_sat, s_sat, power)
    return ReactionWheelOutput(u_net, u_m, t_sat, s_sat, power)
