"""The coupled attitude step: every attitude-dependent torque evaluated in every RK4 stage.

Gravity-gradient, aerodynamic, solar-pressure and magnetic (residual dipole + coils) torques
depend on the attitude: in body axes they turn with the body. A torque evaluated once and held
in body axes over a step lags the attitude of a tumbling body by half a step, so the attitude
error of the step becomes first order in dt (issue 15: ~4e-3 rad per orbit at dt = 0.1 s with
gravity gradient and products of inertia). Here each RK4 stage rotates the *inertial*
quantities into its own body frame (the stage's quaternion) and evaluates the torques there, so
the step keeps RK4's fourth order (tests/test_coupled.py).

Inputs at the three stage times of a step (s = 0, 1/2, 1), ``held`` (3, HELD_ROWS, 3):
    H_R    unit position r_i / |r_i| (ECI)
    H_V    unit velocity relative to the co-rotating air (ECI)
    H_S    unit spacecraft -> Sun direction (ECI)
    H_B    geomagnetic field B_i [T] (ECI)
    H_M    body-fixed magnetic dipole [A m^2] (the coils' step mean + the residual dipole)
    H_TAU  body-fixed torque [N m] (thrusters, a caller's control torque)
    H_SCAL [3 mu / |r|^3 [1/s^2], 0.5 rho |v_rel|^2 [Pa], solar pressure (shadowed) [Pa]]
    H_K    [eddy-current coefficient k_e [m^4/Ohm] (0 unless DIST_EDDY_CURRENT), 0, 0]
The caller fills them (:func:`held_fill_k`, :func:`held_dipole_k`, :func:`hermite_k`):
``simulator.sim_step`` interpolates everything over its step, the task kernels interpolate the
orbit over the control period and hold the field, density and pressure over it
(docs/environment.md, "Torques inside the step", gives the error of each hold).

Torques in the body frame of a stage with quaternion q (not necessarily unit: RK4's stage
quaternions are off by O(dt^2); the DCM is scaled by 1/|q|^2, which is exact for any q):
    gravity gradient  k_gg u x (J u),            u = R r_hat           (disturbances.py)
    aero             -q_dyn (sum_f w_f c_f) x u,  u = R v_hat, w_f = C_D,f A_f max(n_f . u, 0)
    SRP              (sum_f k_s,f c_f) x u + sum_f k_n,f (c_f x n_f),  u = R s_hat,
                     k_s,f = -P A_f cos_f (1 - rho_s,f), k_n,f = -2 P A_f cos_f (rho_s,f cos_f
                     + rho_d,f / 3), cos_f = max(n_f . u, 0)
    magnetic          m x (R B)
    eddy current      k_e (w x R B) x R B,       w the stage's rate (disturbances.py)
The same models as ``disturbances.disturbance_torque_force_k`` (regrouped per facet, without
branches), which the environment still uses for the reported torque and the orbit's force.
"""

from __future__ import annotations

import math

from numba import njit

from ._stack import stack_empty
from .atmosphere import air_velocity_rel_i_k
from .disturbances import (
    DIST_AERO,
    DIST_EDDY_CURRENT,
    DIST_GRAVITY_GRADIENT,
    DIST_RESIDUAL_DIPOLE,
    DIST_SRP,
)
from .dynamics import (
    EULER,
    _attitude_deriv_minv_k,
    _effective_inertia_inverse_k,
    rk4_finish_k,
    rk4_stage_state_k,
)

__all__ = [
    "HELD_ROWS",
    "H_B",
    "H_K",
    "H_M",
    "H_R",
    "H_S",
    "H_SCAL",
    "H_TAU",
    "H_V",
    "MAX_SUBSTEPS",
    "SPLIT_MAX_STATE",
    "SPLIT_MIN_FRACTION",
    "coupled_step_k",
    "facet_kinks_on_k",
    "first_crossing_k",
    "held_between_k",
    "held_fill_k",
    "held_dipole_k",
    "hermite_k",
    "stage_torque_k",
]

H_R, H_V, H_S, H_B, H_M, H_TAU, H_SCAL, H_K = 0, 1, 2, 3, 4, 5, 6, 7
HELD_ROWS = 8


@njit(cache=True, inline="always")
def _dcm_k(q):
    """dcm_bi of q / |q| (rotations.quat_to_dcm_k) as 9 scalars, row by row, for a
    quaternion q (4,) of any norm > 0 (RK4's stage quaternions are off unit by O(dt^2); the
    1/|q|^2 scaling is exact for any q)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    s = 1.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    s2 = 2.0 * s
    return ((q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3) * s, (q1 * q2 + q0 * q3) * s2,
            (q1 * q3 - q0 * q2) * s2, (q1 * q2 - q0 * q3) * s2,
            (q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3) * s, (q0 * q1 + q2 * q3) * s2,
            (q0 * q2 + q1 * q3) * s2, (q2 * q3 - q0 * q1) * s2,
            (q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3) * s)


@njit(cache=True, inline="always")
def stage_torque_k(q, h, flags, inertia, area, normal, cop, cd, rho_s, rho_d, out):
    """Total external torque (3,) [N m] in the body frame of quaternion q (4,) (any norm > 0)
    from the inputs h (HELD_ROWS, 3) of this stage's time; flags: the DIST_* mask (the
    magnetic term is always on: h[H_M] holds whatever dipole is there). The eddy-current term
    (DIST_EDDY_CURRENT and h[H_K, 0] > 0) reads the stage's rate from q[4:7]: pass the packed
    state [q, omega, ...] as coupled_step_k does."""
    d00, d01, d02, d10, d11, d12, d20, d21, d22 = _dcm_k(q)
    # magnetic: m x (R B)
    b = h[H_B]
    bx = d00 * b[0] + d01 * b[1] + d02 * b[2]
    by = d10 * b[0] + d11 * b[1] + d12 * b[2]
    bz = d20 * b[0] + d21 * b[1] + d22 * b[2]
    m = h[H_M]
    tx = h[H_TAU, 0] + m[1] * bz - m[2] * by
    ty = h[H_TAU, 1] + m[2] * bx - m[0] * bz
    tz = h[H_TAU, 2] + m[0] * by - m[1] * bx
    k_e = h[H_K, 0]
    if flags & DIST_EDDY_CURRENT and k_e > 0.0:  # k_e (w x B) x B, w the stage's rate
        wx = q[5] * bz - q[6] * by
        wy = q[6] * bx - q[4] * bz
        wz = q[4] * by - q[5] * bx
        tx += k_e * (wy * bz - wz * by)
        ty += k_e * (wz * bx - wx * bz)
        tz += k_e * (wx * by - wy * bx)
    if flags & DIST_GRAVITY_GRADIENT:
        r = h[H_R]
        ux = d00 * r[0] + d01 * r[1] + d02 * r[2]
        uy = d10 * r[0] + d11 * r[1] + d12 * r[2]
        uz = d20 * r[0] + d21 * r[1] + d22 * r[2]
        j = inertia
        jx = j[0, 0] * ux + j[0, 1] * uy + j[0, 2] * uz
        jy = j[1, 0] * ux + j[1, 1] * uy + j[1, 2] * uz
        jz = j[2, 0] * ux + j[2, 1] * uy + j[2, 2] * uz
        k = h[H_SCAL, 0]
        tx += k * (uy * jz - uz * jy)
        ty += k * (uz * jx - ux * jz)
        tz += k * (ux * jy - uy * jx)
    n_f = area.shape[0]
    q_dyn = h[H_SCAL, 1]
    if flags & DIST_AERO and q_dyn > 0.0:
        v = h[H_V]
        ux = d00 * v[0] + d01 * v[1] + d02 * v[2]
        uy = d10 * v[0] + d11 * v[1] + d12 * v[2]
        uz = d20 * v[0] + d21 * v[1] + d22 * v[2]
        wx, wy, wz = 0.0, 0.0, 0.0
        for f in range(n_f):
            c = normal[f, 0] * ux + normal[f, 1] * uy + normal[f, 2] * uz
            if not c > 0.0:
                continue  # facing away: its max(c, 0) = 0 adds exact zeros (skipped)
            w = cd[f] * area[f] * c
            wx += w * cop[f, 0]
            wy += w * cop[f, 1]
            wz += w * cop[f, 2]
        tx -= q_dyn * (wy * uz - wz * uy)
        ty -= q_dyn * (wz * ux - wx * uz)
        tz -= q_dyn * (wx * uy - wy * ux)
    p = h[H_SCAL, 2]
    if flags & DIST_SRP and p > 0.0:
        sv = h[H_S]
        ux = d00 * sv[0] + d01 * sv[1] + d02 * sv[2]
        uy = d10 * sv[0] + d11 * sv[1] + d12 * sv[2]
        uz = d20 * sv[0] + d21 * sv[1] + d22 * sv[2]
        ax, ay, az = 0.0, 0.0, 0.0
        for f in range(n_f):
            nx, ny, nz = normal[f, 0], normal[f, 1], normal[f, 2]
            c = nx * ux + ny * uy + nz * uz
            if not c > 0.0:
                continue  # in its own shadow: exact zeros (skipped)
            a = -p * area[f] * c
            k_s = a * (1.0 - rho_s[f])
            k_n = a * 2.0 * (rho_s[f] * c + rho_d[f] / 3.0)
            cx, cy, cz = cop[f, 0], cop[f, 1], cop[f, 2]
            ax += k_s * cx
            ay += k_s * cy
            az += k_s * cz
            tx += k_n * (cy * nz - cz * ny)
            ty += k_n * (cz * nx - cx * nz)
            tz += k_n * (cx * ny - cy * nx)
        tx += ay * uz - az * uy
        ty += az * ux - ax * uz
        tz += ax * uy - ay * ux
    out[0], out[1], out[2] = tx, ty, tz


#: The step's split at facet crossings (:func:`coupled_step_k`): at most this many RK4 sub-steps
#: per step, no split closer than SPLIT_MIN_FRACTION of the step to a sub-step's ends, and only for
#: states of up to SPLIT_MAX_STATE entries (7 + wheels; larger states take the plain step).
MAX_SUBSTEPS = 10
SPLIT_MIN_FRACTION = 1e-9
SPLIT_MAX_STATE = 32


@njit(cache=True, inline="always")
def _rk4_k(x, inertia, inertia_rate, axes, js, held, flags, area, normal, cop, cd, rho_s, rho_d,
           wheel_torque, dt, method, minv, work, out):
    """One RK4 (or Euler) step of x by dt into out, the torque of each stage from that stage's
    attitude and the inputs held[0] (start), held[1] (middle), held[2] (end)."""
    tau = stack_empty(3)
    stage_torque_k(x, held[0], flags, inertia, area, normal, cop, cd, rho_s, rho_d, tau)
    _attitude_deriv_minv_k(x, inertia, inertia_rate, axes, js, tau, wheel_torque, minv, work[0])
    if method != EULER:
        for st in range(1, 4):
            rk4_stage_state_k(x, work, st, dt)
            xt = work[4]
            stage_torque_k(xt, held[1 if st < 3 else 2], flags, inertia, area, normal, cop, cd,
                           rho_s, rho_d, tau)
            _attitude_deriv_minv_k(xt, inertia, inertia_rate, axes, js, tau, wheel_torque, minv,
                                   work[st])
    rk4_finish_k(x, work, dt, method, out)


@njit(cache=True, inline="always")
def facet_kinks_on_k(held, flags):
    """Whether a facet term with a kink (drag, SRP) is on anywhere in a step: its flag set and
    its dynamic pressure (or solar pressure) > 0 at one of the three stage times."""
    aero = (flags & DIST_AERO) != 0 and (held[0, H_SCAL, 1] > 0.0 or held[1, H_SCAL, 1] > 0.0
                                         or held[2, H_SCAL, 1] > 0.0)
    srp = (flags & DIST_SRP) != 0 and (held[0, H_SCAL, 2] > 0.0 or held[1, H_SCAL, 2] > 0.0
                                       or held[2, H_SCAL, 2] > 0.0)
    return aero, srp


@njit(cache=True, inline="always")
def _to_body_k(q, v, w):
    """R(q) v and R(q) w (3,) each, R = dcm_bi of q / |q| (q any norm > 0): two directions
    (ECI) in the body frame of q, as 6 scalars."""
    d00, d01, d02, d10, d11, d12, d20, d21, d22 = _dcm_k(q)
    return (d00 * v[0] + d01 * v[1] + d02 * v[2], d10 * v[0] + d11 * v[1] + d12 * v[2],
            d20 * v[0] + d21 * v[1] + d22 * v[2], d00 * w[0] + d01 * w[1] + d02 * w[2],
            d10 * w[0] + d11 * w[1] + d12 * w[2], d20 * w[0] + d21 * w[1] + d22 * w[2])


@njit(cache=True, inline="always")
def _root_k(c0, c1, best):
    """min(best, c0 / (c0 - c1)) if c0 and c1 have strictly opposite signs, else best."""
    if (c0 > 0.0 and c1 < 0.0) or (c0 < 0.0 and c1 > 0.0):
        frac = c0 / (c0 - c1)
        if frac < best:
            return frac
    return best


@njit(cache=True, inline="always")
def first_crossing_k(qa, ha, qb, hb, aero, srp, area, normal, cd):
    """Fraction in (0, 1) of the way from a to b (attitudes qa, qb (4,), inputs ha, hb
    (HELD_ROWS, 3)) at which the first facet with a nonzero coefficient turns edge-on to the
    flow (aero) or to the Sun (srp): the linear root c_a / (c_a - c_b) of its cosine c = n_f . u
    over the facets whose cosine changes sign strictly; 2.0 if none."""
    vax, vay, vaz, sax, say, saz = _to_body_k(qa, ha[H_V], ha[H_S])
    vbx, vby, vbz, sbx, sby, sbz = _to_body_k(qb, hb[H_V], hb[H_S])
    best = 2.0
    for f in range(area.shape[0]):
        nx, ny, nz = normal[f, 0], normal[f, 1], normal[f, 2]
        if area[f] == 0.0:
            continue
        if aero and cd[f] != 0.0:
            best = _root_k(nx * vax + ny * vay + nz * vaz, nx * vbx + ny * vby + nz * vbz, best)
        if srp:
            best = _root_k(nx * sax + ny * say + nz * saz, nx * sbx + ny * sby + nz * sbz, best)
    return best


@njit(cache=True, inline="always")
def held_between_k(held, s_a, s_b, out):
    """Inputs out (3, HELD_ROWS, 3) at the stage times s_a, (s_a + s_b) / 2, s_b (fractions of
    the step) from the quadratic through held[0], held[1], held[2] at s = 0, 1/2, 1: exact for
    constant inputs, O(dt^3) for the smooth orbit rows."""
    for k in range(3):
        s = s_a if k == 0 else (0.5 * (s_a + s_b) if k == 1 else s_b)
        l0 = 2.0 * (s - 0.5) * (s - 1.0)
        l1 = -4.0 * s * (s - 1.0)
        l2 = 2.0 * s * (s - 0.5)
        for r in range(HELD_ROWS):
            for j in range(3):
                out[k, r, j] = l0 * held[0, r, j] + l1 * held[1, r, j] + l2 * held[2, r, j]


@njit(cache=True, inline="always")
def coupled_step_k(x, inertia, inertia_rate, axes, js, held, flags, area, normal, cop, cd,
                   rho_s, rho_d, wheel_torque, dt, method, work, out):
    """Advance one spacecraft's packed state x = [q, omega, wheel_rate] (7 + W,) by dt into out,
    the torque of each stage from that stage's attitude (:func:`stage_torque_k`, inputs
    held[0] at the step start, held[1] at its middle, held[2] at its end); wheel_torque (W,)
    held over the step; method a ``dynamics`` code (RK4, RK4_EXACT_QUAT, EULER); work
    (5, 7 + W) scratch. The RK4 of ``dynamics._step_one`` (its stage states and its end,
    :func:`dynamics.rk4_stage_state_k`, :func:`dynamics.rk4_finish_k`), the torque evaluated
    per stage; the stages run in a loop so that one copy of the torque model is compiled.

    Facet crossings: drag's and SRP's max(n_f . u, 0) put a kink in the torque where a facet
    turns edge-on to the flow or the Sun, and an RK4 step across one is second order. With
    either term on (RK4 methods, a state of <= SPLIT_MAX_STATE entries) the step is tried
    whole; if a facet's cosine changes sign between its start and the trial's end
    (:func:`first_crossing_k`), it is tried again up to the linear root (the inputs at the
    sub-step's stage times from :func:`held_between_k`); a sub-step is kept once no facet
    changes sign inside it (so a root that overshot is refined by the secant of the shorter
    sub-step), and the rest of the step is tried the same way (which refines a root that fell
    short). At most MAX_SUBSTEPS sub-steps, the last one reaching the step's end unchecked; no
    split within SPLIT_MIN_FRACTION of a sub-step's ends (no zero-length sub-step). A step
    without a crossing is the plain step to the last bit."""
    minv = _effective_inertia_inverse_k(inertia, axes, js)  # shared by the stages
    n = x.shape[0]
    aero, srp = facet_kinks_on_k(held, flags)
    if method == EULER or n > SPLIT_MAX_STATE:
        aero, srp = False, False
    split = aero or srp
    buf_a, buf_b = stack_empty(SPLIT_MAX_STATE), stack_empty(SPLIT_MAX_STATE)
    hs = stack_empty((3, HELD_ROWS, 3))
    src, dst = buf_a[:n], buf_b[:n]
    for j in range(n):
        src[j] = x[j]
    s_a, s_b = 0.0, 1.0
    for it in range(MAX_SUBSTEPS):
        if it == MAX_SUBSTEPS - 1:
            s_b = 1.0  # the last sub-step reaches the end, unchecked
        if s_a == 0.0 and s_b == 1.0:
            hv = held
            h_sub = dt
        else:
            held_between_k(held, s_a, s_b, hs)
            hv = hs
            h_sub = (s_b - s_a) * dt
        _rk4_k(src, inertia, inertia_rate, axes, js, hv, flags, area, normal, cop, cd, rho_s,
               rho_d, wheel_torque, h_sub, method, minv, work, dst)
        if split and it < MAX_SUBSTEPS - 1:
            frac = first_crossing_k(src, hv[0], dst, hv[2], aero, srp, area, normal, cd)
            s_c = s_a + (s_b - s_a) * frac
            if frac < 1.0 and s_c - s_a >= SPLIT_MIN_FRACTION and s_b - s_c >= SPLIT_MIN_FRACTION:
                s_b = s_c  # a crossing inside: the sub-step again, up to its linear root
                continue
        if s_b == 1.0:
            break
        src, dst = dst, src  # a sub-step up to a crossing: the rest of the step from its end
        s_a, s_b = s_b, 1.0
    for j in range(n):
        out[j] = dst[j]


@njit(cache=True, inline="always")
def held_fill_k(h, r_i, v_i, sun_i, mag_i, rho, pressure, mu, tau_b):
    """Inputs h (HELD_ROWS, 3) of one stage time from the ECI state r_i, v_i (3,) [m, m/s],
    the Sun sun_i (3,) [m], the field mag_i (3,) [T], density rho [kg/m^3], solar pressure
    [Pa] and the body-fixed torque tau_b (3,) [N m]; the dipole row H_M is
    :func:`held_dipole_k`'s.
    """
    r2 = r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2]
    rn = math.sqrt(r2)
    vr = stack_empty(3)
    air_velocity_rel_i_k(r_i, v_i, vr)
    v2 = vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2]
    vn = math.sqrt(v2)
    inv_v = 1.0 / vn if vn > 0.0 else 0.0
    sx, sy, sz = sun_i[0] - r_i[0], sun_i[1] - r_i[1], sun_i[2] - r_i[2]
    sn = math.sqrt(sx * sx + sy * sy + sz * sz)
    inv_s = 1.0 / sn if sn > 0.0 else 0.0
    h[H_S, 0], h[H_S, 1], h[H_S, 2] = sx * inv_s, sy * inv_s, sz * inv_s
    for j in range(3):
        h[H_R, j] = r_i[j] / rn
        h[H_V, j] = vr[j] * inv_v
        h[H_B, j] = mag_i[j]
        h[H_TAU, j] = tau_b[j]
    h[H_SCAL, 0] = 3.0 * mu / (r2 * rn)
    h[H_SCAL, 1] = 0.5 * rho * v2
    h[H_SCAL, 2] = pressure


@njit(cache=True, inline="always")
def hermite_k(r0, v0, r1, v1, span, s, r_out, v_out):
    """Cubic Hermite interpolation of an orbit arc at fraction s of its span [s]: r_out,
    v_out (3,) from the end states r0, v0, r1, v1 (3,). Position error O(span^4 |r''''|)."""
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = 2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, 3.0 * s2 - 2.0 * s3, s3 - s2
    g00, g10, g11 = (6.0 * s2 - 6.0 * s) / span, 3.0 * s2 - 4.0 * s + 1.0, 3.0 * s2 - 2.0 * s
    for j in range(3):
        r_out[j] = h00 * r0[j] + h10 * span * v0[j] + h01 * r1[j] + h11 * span * v1[j]
        v_out[j] = g00 * (r0[j] - r1[j]) + g10 * v0[j] + g11 * v1[j]


@njit(cache=True, inline="always")
def held_dipole_k(h, flags, dipole_b, m_res_b, eddy_k=0.0):
    """The spacecraft's rows of h: H_M = dipole_b (3,) [A m^2] (coils) plus the residual dipole
    m_res_b (3,) when DIST_RESIDUAL_DIPOLE is in flags; H_K = the eddy-current coefficient
    eddy_k [m^4/Ohm] when DIST_EDDY_CURRENT is (else 0)."""
    res = 1.0 if flags & DIST_RESIDUAL_DIPOLE else 0.0
    for j in range(3):
        h[H_M, j] = dipole_b[j] + res * m_res_b[j]
    h[H_K, 0] = eddy_k if flags & DIST_EDDY_CURRENT else 0.0
    h[H_K, 1] = 0.0
    h[H_K, 2] = 0.0
