"""Geomagnetic field: IGRF-14 to degree 13 and its centred tilted dipole, in NED and in ECI.

Model
-----
The IGRF is minus the gradient of a scalar potential in geocentric spherical coordinates
(r, colatitude theta = t, longitude phi), with Schmidt semi-normalised associated Legendre
functions P_n^m and reference radius a = 6371.2 km (Alken et al. 2021; IAGA V-MOD 2024):

    V = a sum_{n=1}^{13} (a/r)^(n+1) sum_{m=0}^{n} (g_n^m cos m phi + h_n^m sin m phi) P_n^m(cos t)
    B = -grad V:  B_r = -dV/dr,  B_theta = -(1/r) dV/dtheta,  B_phi = -(1/(r sin theta)) dV/dphi.

The Gauss coefficients are interpolated linearly in decimal year between the 5-year epochs
1900.0 .. 2025.0 and extrapolated over 2025.0 .. 2030.0 with the predictive secular variation
(the loader stores that as a 2030.0 row equal to ``g_2025 + 5 yr x SV``, so one linear
interpolation covers 1900-2030). P_n^m and dP_n^m/dtheta come from the standard Schmidt
recursions in n for fixed m, started from the sectoral terms P_m^m = sqrt((2m-1)/(2m)) sin theta
P_{m-1}^{m-1} (Langel 1987, *Geomagnetism* vol. 1, ch. 4; Winch et al. 2005, GJI 160:487).
B_phi needs P_n^m / sin theta; it is carried by its own recursion Q_n^m = P_n^m / sin theta
(same recursion in n, Q_1^1 = 1), so nothing is divided by sin theta and the poles need no
special case: there B_phi is the exact limit. The recursion constants are tabulated for
n <= 13 (computed on the fly above that, so higher-degree coefficient sets also work).

Time: the model's clock is the decimal year (as the IAGA reference programs take it);
:func:`mag_field_i_k` forms it from the UTC Julian date as year + elapsed fraction of that
calendar year (:func:`cubesat_env.timescale.decimal_year_k`). ppigrf instead interpolates
linearly in elapsed time between 1 January of each epoch; the two differ by at most 0.6 day of
secular variation (measured against ppigrf at 3,000 random points 2015-2030: 0.34 nT max at the
surface, 0.29 nT at 200-1,200 km; 3.3e-4 nT at the same interpolation instant).

Coefficient arrays in kernels
-----------------------------
Kernels take the coefficients as ordinary arguments ``g, h, epochs, nmax`` (``g[k, n, m]``,
``h[k, n, m]`` in tesla, ``epochs[k]`` in decimal years), not as module globals. numba would
freeze global arrays into the compiled code as constants: the on-disk cache would then not
notice a changed data file, and another coefficient set (IGRF-13, a truncated model, a test
field) would need a recompile. :class:`MagModel` holds one set; :data:`IGRF14` is the packaged
one, and ``mag_field_i_k(r_i, jd_utc, code, *IGRF14, out)`` passes it into compiled code.

Kernels (``*_k``) are ``numba.njit(cache=True)`` functions on one element; vector results go
into ``out`` (not aliasing the inputs). Kernels do not raise: outside 1900-2030 they extrapolate
the end segments linearly. Public functions broadcast over leading axes and raise ValueError
outside 1900-2030.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from cubesat_env.frames import (
    _rz_apply_k,
    dcm_ned_e_trig_k,
    ecef_to_eci_k,
    geodetic_to_ecef_k,
    spherical_from_cartesian_k,
)
from cubesat_env.timescale import decimal_year, decimal_year_k, gmst_rad_k

from ._checks import mode_code
from ._stack import stack_empty

__all__ = [
    "MAG_MODELS",
    "MAG_IGRF",
    "MAG_DIPOLE",
    "IGRF_R_REF_M",
    "IGRF_NMAX",
    "IGRF_YEAR_MIN",
    "IGRF_YEAR_MAX",
    "MagModel",
    "IGRF14",
    "load_igrf_coeffs",
    "igrf_geocentric_k",
    "igrf_potential_k",
    "igrf_ned_k",
    "dipole_e_k",
    "mag_field_i_k",
    "mag_field_i_batch",
    "igrf_geocentric",
    "igrf_potential",
    "igrf_ned",
    "dipole_moment_e",
    "mag_field_i",
]

#: Model names -> integer codes used by the kernels.
MAG_MODELS = {"igrf": 0, "dipole": 1}
MAG_IGRF = 0
MAG_DIPOLE = 1
#: IGRF reference radius a [m].
IGRF_R_REF_M = 6371200.0
#: Maximum degree/order of IGRF-14.
IGRF_NMAX = 13
#: Validity range of IGRF-14 [decimal year] (2025-2030: predictive secular variation).
IGRF_YEAR_MIN = 1900.0
IGRF_YEAR_MAX = 2030.0

_NT_TO_T = 1e-9
_HALF_PI = 0.5 * math.pi
_DATA_FILE = "igrf14_coeffs.txt"


def _recursion_tables(nmax: int) -> tuple[NDArray[np.float64], ...]:
    """Constants of the Schmidt recursions (pure numbers; frozen into the kernels by numba).

    P_n^m = a1[n, m] cos(t) P_{n-1}^m - a2[n, m] P_{n-2}^m with a1 = (2n-1)/sqrt(n^2-m^2),
    a2 = sqrt((n-1)^2-m^2)/sqrt(n^2-m^2); P_m^m = km[m] sin(t) P_{m-1}^{m-1},
    km = sqrt((2m-1)/(2m)) for m >= 2. Degrees above the table are computed on the fly.
    """
    a1 = np.zeros((nmax + 1, nmax + 1))
    a2 = np.zeros((nmax + 1, nmax + 1))
    km = np.zeros(nmax + 1)
    for n in range(1, nmax + 1):
        for m in range(n):
            rn = 1.0 / math.sqrt(n * n - m * m)
            a1[n, m] = (2.0 * n - 1.0) * rn
            a2[n, m] = math.sqrt((n - 1) * (n - 1) - m * m) * rn
    for m in range(2, nmax + 1):
        km[m] = math.sqrt((2.0 * m - 1.0) / (2.0 * m))
    return a1, a2, km


_REC_A1, _REC_A2, _REC_KM = _recursion_tables(IGRF_NMAX)


# --------------------------------------------------------------------------------------
# coefficients
# --------------------------------------------------------------------------------------


class MagModel(NamedTuple):
    """One set of Gauss coefficients, in the order the kernels take them (``*model``)."""

    #: g[k, n, m] [T] at epochs[k]; n, m in 0..nmax (g[:, 0, 0] = 0).
    g_t: NDArray[np.float64]
    #: h[k, n, m] [T]; h[:, :, 0] = 0.
    h_t: NDArray[np.float64]
    #: epochs[k] [decimal year], increasing.
    epochs_yr: NDArray[np.float64]
    #: Maximum degree the arrays hold.
    nmax: int


def _sv_end_year(label: str) -> float:
    """'2025-30' -> 2030.0 (end of the secular-variation column's interval)."""
    start, _, end = label.partition("-")
    if not start.isdigit() or not end.isdigit() or len(end) > len(start):
        raise ValueError(f"secular-variation column label {label!r} is not of the form 2025-30")
    return float(start[: len(start) - len(end)] + end)


def load_igrf_coeffs(
    path: str | Path | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Read an IGRF coefficient table (``cubesat_env/data/igrf14_coeffs.txt`` by default).

    Format (as IAGA's ``igrfNNcoeffs.txt``): ``#`` comment lines, a header
    ``g/h n m <epoch> ... <epoch> <YYYY-YY>``, then one row per coefficient: ``g`` or ``h``,
    n, m, the values [nT] at each epoch and the secular variation [nT/yr] of the last column.

    Returns ``(g_t, h_t, epochs_yr)``: g[k, n, m] and h[k, n, m] [T], shape (nt, nmax+1, nmax+1),
    and epochs (nt,) [yr]. The secular-variation column becomes one more epoch at the end of
    its interval (2030.0), ``c_end = c_last + (end - last) * SV``, so that linear interpolation
    over the last segment is the SV extrapolation.
    """
    if path is None:
        text = resources.files("cubesat_env").joinpath("data", _DATA_FILE).read_text()
    else:
        text = Path(path).read_text()
    lines = [ln.split() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines or lines[0][:3] != ["g/h", "n", "m"]:
        raise ValueError("coefficient table: expected a header line 'g/h n m <epochs> <SV>'")
    labels = lines[0][3:]
    epochs = [float(e) for e in labels[:-1]]
    sv_end = _sv_end_year(labels[-1])
    n_col = len(labels)
    rows = lines[1:]
    nmax = max(int(r[1]) for r in rows)
    nt = len(epochs) + 1
    g = np.zeros((nt, nmax + 1, nmax + 1))
    h = np.zeros((nt, nmax + 1, nmax + 1))
    seen = set()
    for r in rows:
        kind, n, m = r[0], int(r[1]), int(r[2])
        if kind not in ("g", "h") or not (0 <= m <= n) or n < 1 or (kind == "h" and m == 0):
            raise ValueError(f"coefficient table: bad row {' '.join(r[:3])}")
        if len(r) != 3 + n_col:
            raise ValueError(f"coefficient table: row {kind} {n} {m} has {len(r) - 3} values, "
                             f"expected {n_col}")
        if (kind, n, m) in seen:
            raise ValueError(f"coefficient table: duplicate row {kind} {n} {m}")
        seen.add((kind, n, m))
        vals = np.array([float(v) for v in r[3:]])
        target = g if kind == "g" else h
        target[:-1, n, m] = vals[:-1]
        target[-1, n, m] = vals[-2] + (sv_end - epochs[-1]) * vals[-1]
    expected = nmax * (nmax + 2)
    if len(seen) != expected:
        raise ValueError(f"coefficient table: {len(seen)} coefficients, expected {expected}")
    eps = np.array([*epochs, sv_end])
    if np.any(np.diff(eps) <= 0.0):
        raise ValueError("coefficient table: epochs must increase")
    return g * _NT_TO_T, h * _NT_TO_T, eps


def _packaged_model() -> MagModel:
    g, h, eps = load_igrf_coeffs()
    for a in (g, h, eps):
        a.setflags(write=False)
    return MagModel(g, h, eps, g.shape[1] - 1)


#: The packaged IGRF-14 coefficients (read-only arrays), 1900.0-2030.0, degree 13.
IGRF14 = _packaged_model()


# --------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _epoch_weight_k(decimal_year, epochs):
    """Segment k and weight w: coefficient = (1 - w) c[k] + w c[k+1]; extrapolates at the ends."""
    nt = epochs.shape[0]
    x = (decimal_year - epochs[0]) / (epochs[1] - epochs[0])
    k = 0
    if x > 0.0:
        k = int(min(x, nt - 2.0))
    while k > 0 and decimal_year < epochs[k]:
        k -= 1
    while k < nt - 2 and decimal_year >= epochs[k + 1]:
        k += 1
    return k, (decimal_year - epochs[k]) / (epochs[k + 1] - epochs[k])


#: Most lanes of one :func:`igrf_synth_lanes_k` call (its per-lane recursion state lives on the
#: stack).
IGRF_LANES = 32


@njit(cache=True, inline="always")
def igrf_synth_lanes_k(count, r_m, cos_colat, sin_colat, cos_lon, sin_lon, decimal_year, g, h,
                       epochs, nmax, out, v_out):
    """Spherical-harmonic synthesis of lanes 0..count-1 (count <= IGRF_LANES): out[l] =
    (B_r, B_theta, B_phi) [T] and v_out[l] = V [T m] at geocentric r_m[l] [m], the cosine and
    sine of colatitude and longitude of lane l and decimal_year[l] (all (>= count,) arrays;
    the trigonometric values, not the angles: :func:`field_geometry_k` forms them from the
    position without any trigonometric call).

    Every lane does exactly the arithmetic of a lane computed alone, in the same order (the
    results do not depend on the other lanes); the loop over the lanes is the innermost one,
    so that one step of the Legendre recursion and of the sums serves all lanes at once (SIMD,
    and independent dependency chains) instead of one serial chain per lane. Inlined: called
    with a constant count of 1 (:func:`_igrf_synth_k`) it compiles to the scalar recursion.
    """
    nmax = min(nmax, g.shape[1] - 1)
    kk = stack_empty(IGRF_LANES)  # epoch segment (exact small integers)
    w1 = stack_empty(IGRF_LANES)
    w0 = stack_empty(IGRF_LANES)
    ct, st, c1, s1 = cos_colat, sin_colat, cos_lon, sin_lon
    ar = stack_empty(IGRF_LANES)
    v = stack_empty(IGRF_LANES)
    br = stack_empty(IGRF_LANES)
    bt = stack_empty(IGRF_LANES)
    bp = stack_empty(IGRF_LANES)
    # sectoral P_m^m, dP_m^m/dtheta, Q_m^m = P_m^m / sin(theta); cos(m phi), sin(m phi);
    # (a/r)^(m+2); then the recursion in n: P_{n-1}, P_{n-2} (p1, p2 ...), (a/r)^(n+2)
    p_mm = stack_empty(IGRF_LANES)
    dp_mm = stack_empty(IGRF_LANES)
    q_mm = stack_empty(IGRF_LANES)
    cm = stack_empty(IGRF_LANES)
    sm = stack_empty(IGRF_LANES)
    ar_m = stack_empty(IGRF_LANES)
    p1 = stack_empty(IGRF_LANES)
    dp1 = stack_empty(IGRF_LANES)
    q1 = stack_empty(IGRF_LANES)
    p2 = stack_empty(IGRF_LANES)
    dp2 = stack_empty(IGRF_LANES)
    q2 = stack_empty(IGRF_LANES)
    arn = stack_empty(IGRF_LANES)
    for lane in range(count):
        k, w = _epoch_weight_k(decimal_year[lane], epochs)
        kk[lane] = k
        w1[lane] = w
        w0[lane] = 1.0 - w
        ar[lane] = IGRF_R_REF_M / r_m[lane]
        v[lane] = 0.0
        br[lane] = 0.0
        bt[lane] = 0.0
        bp[lane] = 0.0
        p_mm[lane] = 1.0
        dp_mm[lane] = 0.0
        q_mm[lane] = 0.0
        cm[lane] = 1.0
        sm[lane] = 0.0
        ar_m[lane] = ar[lane] * ar[lane]
    for m in range(nmax + 1):
        km = 0.0
        if m > 1:
            if m <= IGRF_NMAX:
                km = _REC_KM[m]
            else:
                km = math.sqrt((2.0 * m - 1.0) / (2.0 * m))
        for lane in range(count):
            if m == 1:
                p_mm[lane] = st[lane]
                dp_mm[lane] = ct[lane]
                q_mm[lane] = 1.0
            elif m > 1:
                dp_mm[lane] = km * (ct[lane] * p_mm[lane] + st[lane] * dp_mm[lane])
                p_mm[lane] = km * st[lane] * p_mm[lane]
                q_mm[lane] = km * st[lane] * q_mm[lane]
            if m > 0:
                c_new = cm[lane] * c1[lane] - sm[lane] * s1[lane]
                sm[lane] = sm[lane] * c1[lane] + cm[lane] * s1[lane]
                cm[lane] = c_new
                ar_m[lane] *= ar[lane]
            # degree n = m, then the recursion in n (P_{n-2} term vanishes at n = m + 1)
            p1[lane] = p_mm[lane]
            dp1[lane] = dp_mm[lane]
            q1[lane] = q_mm[lane]
            p2[lane] = 0.0
            dp2[lane] = 0.0
            q2[lane] = 0.0
            arn[lane] = ar_m[lane]
        for n in range(m, nmax + 1):
            if n > m:
                if n <= IGRF_NMAX:
                    a1 = _REC_A1[n, m]
                    a2 = _REC_A2[n, m]
                else:
                    rn = 1.0 / math.sqrt(float(n * n - m * m))
                    a1 = (2.0 * n - 1.0) * rn
                    a2 = math.sqrt(float((n - 1) * (n - 1) - m * m)) * rn
                for lane in range(count):
                    pn = a1 * ct[lane] * p1[lane] - a2 * p2[lane]
                    dpn = a1 * (ct[lane] * dp1[lane] - st[lane] * p1[lane]) - a2 * dp2[lane]
                    qn = a1 * ct[lane] * q1[lane] - a2 * q2[lane]
                    p2[lane] = p1[lane]
                    dp2[lane] = dp1[lane]
                    q2[lane] = q1[lane]
                    p1[lane] = pn
                    dp1[lane] = dpn
                    q1[lane] = qn
                    arn[lane] *= ar[lane]
            if n == 0:
                continue
            for lane in range(count):
                k = int(kk[lane])
                gnm = w0[lane] * g[k, n, m] + w1[lane] * g[k + 1, n, m]
                hnm = w0[lane] * h[k, n, m] + w1[lane] * h[k + 1, n, m]
                t1 = arn[lane] * (gnm * cm[lane] + hnm * sm[lane])
                v[lane] += t1 * p1[lane]
                br[lane] += (n + 1.0) * t1 * p1[lane]
                bt[lane] -= t1 * dp1[lane]
                bp[lane] += m * arn[lane] * (gnm * sm[lane] - hnm * cm[lane]) * q1[lane]
    for lane in range(count):
        out[lane, 0] = br[lane]
        out[lane, 1] = bt[lane]
        out[lane, 2] = bp[lane]
        v_out[lane] = v[lane] * r_m[lane]


@njit(cache=True)
def _igrf_synth_k(r_m, colat_rad, lon_rad, decimal_year, g, h, epochs, nmax, out):
    """Spherical-harmonic synthesis at one point: out = (B_r, B_theta, B_phi) [T]; returns
    V [T m] (:func:`igrf_synth_lanes_k` with one lane)."""
    x = stack_empty((6, 1))
    x[0, 0] = r_m
    x[1, 0] = math.cos(colat_rad)
    x[2, 0] = math.sin(colat_rad)
    x[3, 0] = math.cos(lon_rad)
    x[4, 0] = math.sin(lon_rad)
    x[5, 0] = decimal_year
    b = stack_empty((1, 3))
    v = stack_empty(1)
    igrf_synth_lanes_k(1, x[0], x[1], x[2], x[3], x[4], x[5], g, h, epochs, nmax, b, v)
    out[0] = b[0, 0]
    out[1] = b[0, 1]
    out[2] = b[0, 2]
    return v[0]


@njit(cache=True)
def igrf_geocentric_k(r_m, colat_rad, lon_rad, decimal_year, g, h, epochs, nmax, out):
    """IGRF in geocentric spherical components: out = [B_r, B_theta, B_phi] [T].

    r_m: geocentric radius [m]; colat_rad, lon_rad: geocentric colatitude, longitude [rad];
    decimal_year [yr]; g, h (nt, N+1, N+1) [T]; epochs (nt,) [yr]; nmax: degree used (<= N).
    B_theta points south, B_phi east. Pole-safe (no division by sin(colat)).
    """
    _igrf_synth_k(r_m, colat_rad, lon_rad, decimal_year, g, h, epochs, nmax, out)


@njit(cache=True)
def igrf_potential_k(r_m, colat_rad, lon_rad, decimal_year, g, h, epochs, nmax):
    """IGRF scalar potential V [T m] (B = -grad V) at geocentric (r, colat, lon)."""
    tmp = stack_empty(3)
    return _igrf_synth_k(r_m, colat_rad, lon_rad, decimal_year, g, h, epochs, nmax, tmp)


@njit(cache=True)
def igrf_ned_k(lat_rad, lon_rad, alt_m, decimal_year, g, h, epochs, nmax, out):
    """IGRF at a WGS-84 geodetic point: out = [B_north, B_east, B_down] [T], geodetic NED.

    Geodetic -> ECEF -> geocentric (r, colat); evaluate; rotate the geocentric NED
    components about east by psi = lat_geodetic - lat_geocentric (as ppigrf / the IAGA
    programs do). The geocentric longitude is the geodetic one (also at the poles, where it
    fixes the NED frame as in :func:`cubesat_env.frames.dcm_ned_e_k`).
    """
    geodetic_to_ecef_k(lat_rad, lon_rad, alt_m, out)
    rho, colat, _ = spherical_from_cartesian_k(out)
    _igrf_synth_k(rho, colat, lon_rad, decimal_year, g, h, epochs, nmax, out)
    psi = lat_rad - (_HALF_PI - colat)
    cp = math.cos(psi)
    sp = math.sin(psi)
    bn_c = -out[1]
    bd_c = -out[0]
    out[0] = cp * bn_c + sp * bd_c
    out[1] = out[2]
    out[2] = cp * bd_c - sp * bn_c


@njit(cache=True)
def _dipole_moment_e_k(decimal_year, g, h, epochs, out):
    """Centred-dipole vector in ECEF [T]: (g_1^1, h_1^1, g_1^0) at decimal_year."""
    k, w = _epoch_weight_k(decimal_year, epochs)
    w0 = 1.0 - w
    out[0] = w0 * g[k, 1, 1] + w * g[k + 1, 1, 1]
    out[1] = w0 * h[k, 1, 1] + w * h[k + 1, 1, 1]
    out[2] = w0 * g[k, 1, 0] + w * g[k + 1, 1, 0]


@njit(cache=True)
def _dipole_field_k(m_t, r_m, out):
    """B = (a/r)^3 (3 (m . r_hat) r_hat - m) [T], m and r in the same Cartesian frame.

    This is -grad of V = a (a/r)^2 (m . r_hat), the n = 1 terms of the IGRF potential.
    """
    r = math.sqrt(r_m[0] * r_m[0] + r_m[1] * r_m[1] + r_m[2] * r_m[2])
    ar = IGRF_R_REF_M / r
    ar3 = ar * ar * ar
    ux = r_m[0] / r
    uy = r_m[1] / r
    uz = r_m[2] / r
    mu3 = 3.0 * (m_t[0] * ux + m_t[1] * uy + m_t[2] * uz)
    out[0] = ar3 * (mu3 * ux - m_t[0])
    out[1] = ar3 * (mu3 * uy - m_t[1])
    out[2] = ar3 * (mu3 * uz - m_t[2])


@njit(cache=True)
def dipole_e_k(r_e, decimal_year, g, h, epochs, out):
    """Centred tilted dipole of the IGRF degree-1 terms at r_e [m]: out = B_e [T] (ECEF)."""
    m_e = stack_empty(3)
    _dipole_moment_e_k(decimal_year, g, h, epochs, m_e)
    _dipole_field_k(m_e, r_e, out)


@njit(cache=True, inline="always")
def field_geometry_k(r_i, jd_utc, geo, lane):
    """Where the field of ECI r_i [m] at UTC jd_utc is evaluated, into column lane of geo
    (GEO_ROWS, L): of r_e = R3(GMST) r_i the geocentric radius [m] and the cosine and sine of
    colatitude and longitude (cos = z / rho, sin = sqrt(x^2 + y^2) / rho; x / rxy, y / rxy, and
    longitude 0 on the polar axis, as atan2(0, 0)), the decimal year, cos and sin of GMST
    (rows 0-7; rows 0-5 are the inputs of :func:`igrf_synth_lanes_k`). No trigonometric call
    but GMST's."""
    t = gmst_rad_k(jd_utc)
    c = math.cos(t)
    s = math.sin(t)
    r_e = stack_empty(3)
    _rz_apply_k(c, s, r_i, r_e)  # eci_to_ecef_k
    rxy2 = r_e[0] * r_e[0] + r_e[1] * r_e[1]
    rxy = math.sqrt(rxy2)
    rho = math.sqrt(rxy2 + r_e[2] * r_e[2])
    geo[0, lane] = rho
    geo[1, lane] = r_e[2] / rho
    geo[2, lane] = rxy / rho
    if rxy > 0.0:
        geo[3, lane] = r_e[0] / rxy
        geo[4, lane] = r_e[1] / rxy
    else:
        geo[3, lane] = 1.0
        geo[4, lane] = 0.0
    geo[5, lane] = decimal_year_k(jd_utc)
    geo[6, lane] = c
    geo[7, lane] = s


#: Rows of the geometry array of :func:`field_geometry_k`.
GEO_ROWS = 8


@njit(cache=True, inline="always")
def field_to_eci_k(geo, lane, b_sph, out):
    """ECI field out (3,) [T] from the synthesis b_sph = (B_r, B_theta, B_phi) at column lane
    of geo (:func:`field_geometry_k`): ENV = (B_phi, -B_theta, B_r), NED = dcm_ned_env @ ENV
    (Montalvo eq 53), B_e = dcm_ned_e^T B_ned (eq 54; geocentric latitude: sin lat = cos
    colat), B_i = R3(GMST)^T B_e."""
    b_ned = stack_empty(3)
    b_e = stack_empty(3)
    dcm_ned_e = stack_empty((3, 3))
    b_ned[0] = -b_sph[1]
    b_ned[1] = b_sph[2]
    b_ned[2] = -b_sph[0]
    dcm_ned_e_trig_k(geo[1, lane], geo[2, lane], geo[4, lane], geo[3, lane], dcm_ned_e)
    for j in range(3):  # b_e = dcm_ned_e.T @ b_ned
        b_e[j] = (
            dcm_ned_e[0, j] * b_ned[0] + dcm_ned_e[1, j] * b_ned[1] + dcm_ned_e[2, j] * b_ned[2]
        )
    _rz_apply_k(geo[6, lane], -geo[7, lane], b_e, out)  # ecef_to_eci_k


@njit(cache=True)
def _mag_field_i_work_k(r_i, jd_utc, model, g, h, epochs, nmax, work, out):
    """:func:`mag_field_i_k` with caller-provided scratch ``work`` (6, 3)."""
    if model == MAG_DIPOLE:
        dy = decimal_year_k(jd_utc)
        _dipole_moment_e_k(dy, g, h, epochs, work[0])
        ecef_to_eci_k(work[0], jd_utc, work[1])
        _dipole_field_k(work[1], r_i, out)
        return
    geo = stack_empty((GEO_ROWS, 1))
    field_geometry_k(r_i, jd_utc, geo, 0)
    b_sph = stack_empty((1, 3))
    v = stack_empty(1)
    igrf_synth_lanes_k(1, geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], g, h, epochs, nmax,
                       b_sph, v)
    field_to_eci_k(geo, 0, b_sph[0], out)


@njit(cache=True)
def mag_field_i_k(r_i, jd_utc, model, g, h, epochs, nmax, out):
    """Geomagnetic field in ECI: out = B_i [T] at r_i [m] (ECI), UTC Julian date jd_utc [day].

    model: ``MAG_IGRF`` (0, degree ``nmax``) or ``MAG_DIPOLE`` (1, centred tilted dipole);
    g, h, epochs, nmax: a :class:`MagModel` (``*IGRF14``). Montalvo's chain (eqs 51-54):

    1. r_e = R3(GMST) r_i (:func:`cubesat_env.frames.eci_to_ecef_k`, UT1 = UTC). The seed
       skips this step (its example "assumes the Earth does not rotate").
    2. eq 51: (rho, theta_E, psi_E) = geocentric radius, colatitude, longitude of r_e
       (:func:`cubesat_env.frames.spherical_from_cartesian_k`).
    3. The model in those coordinates gives (B_r, B_theta, B_phi), i.e. ENV =
       (B_phi, -B_theta, B_r); eq 53: B_ned = dcm_ned_env @ B_env = (-B_theta, B_phi, -B_r),
       NED here being the geocentric (spherical) one.
    4. eq 54: B_e = T_IB(0, theta_E + pi, psi_E) B_ned = dcm_ned_e(pi/2 - theta_E, psi_E).T
       B_ned, then B_i = R3(GMST).T B_e.

    Geodetic vs geocentric: IGRF is a function of geocentric (r, theta, phi), so no geodetic
    latitude or height is formed at all (eq 52's spherical-Earth height is not needed) and the
    field is rotated out of the same geocentric frame it was computed in: the chain is exact.
    (Feeding geodetic-NED components, as a geodetic-input model such as the seed's EMM would
    return, through eq 54's geocentric rotation would tilt B by lat_gd - lat_gc, up to
    0.19 deg.) The dipole takes a shortcut with the same result: m = (g11, h11, g10) is rotated
    to ECI and B_i = (a/r)^3 (3 (m . r_hat) r_hat - m) is evaluated there.
    """
    work = stack_empty((6, 3))
    _mag_field_i_work_k(r_i, jd_utc, model, g, h, epochs, nmax, work, out)


@njit(cache=True)
def mag_field_i_batch(r_i, jd_utc, model, g, h, epochs, nmax, out):
    """Batched :func:`mag_field_i_k`: r_i (N, 3) [m], jd_utc (N,) [day] -> out (N, 3) [T]."""
    work = stack_empty((6, 3))
    for n in range(r_i.shape[0]):
        _mag_field_i_work_k(r_i[n], jd_utc[n], model, g, h, epochs, nmax, work, out[n])


# --------------------------------------------------------------------------------------
# batch loops (flattened, contiguous float64)
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _igrf_geocentric_batch(r, colat, lon, dy, g, h, epochs, nmax, out):
    for n in range(r.shape[0]):
        igrf_geocentric_k(r[n], colat[n], lon[n], dy[n], g, h, epochs, nmax, out[n])


@njit(cache=True)
def _igrf_potential_batch(r, colat, lon, dy, g, h, epochs, nmax, out):
    for n in range(r.shape[0]):
        out[n] = igrf_potential_k(r[n], colat[n], lon[n], dy[n], g, h, epochs, nmax)


@njit(cache=True)
def _igrf_ned_batch(lat, lon, alt, dy, g, h, epochs, nmax, out):
    for n in range(lat.shape[0]):
        igrf_ned_k(lat[n], lon[n], alt[n], dy[n], g, h, epochs, nmax, out[n])


@njit(cache=True)
def _dipole_moment_e_batch(dy, g, h, epochs, out):
    for n in range(dy.shape[0]):
        _dipole_moment_e_k(dy[n], g, h, epochs, out[n])


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def _flat(shape: tuple[int, ...], *arrays: ArrayLike) -> list[NDArray[np.float64]]:
    return [
        np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), shape)).ravel()
        for a in arrays
    ]


def _check_years(dy: NDArray[np.float64], coeffs: MagModel) -> None:
    lo, hi = float(coeffs.epochs_yr[0]), float(coeffs.epochs_yr[-1])
    bad = ~((dy >= lo) & (dy <= hi))
    if np.any(bad):
        raise ValueError(
            f"decimal year {dy[bad].ravel()[0]!r} outside the model's validity [{lo}, {hi}]"
        )


def _check_nmax(nmax: int | None, coeffs: MagModel) -> int:
    if nmax is None:
        return coeffs.nmax
    if int(nmax) != nmax or not 1 <= nmax <= coeffs.nmax:
        raise ValueError(f"nmax must be an integer in [1, {coeffs.nmax}], got {nmax!r}")
    return int(nmax)


def _check_finite(**arrays: NDArray[np.float64]) -> None:
    for name, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")


def igrf_geocentric(
    r_m: ArrayLike,
    colat_rad: ArrayLike,
    lon_rad: ArrayLike,
    decimal_year: ArrayLike,
    nmax: int | None = None,
    coeffs: MagModel = IGRF14,
) -> NDArray[np.float64]:
    """IGRF [B_r, B_theta, B_phi] [T], (..., 3), at geocentric radius [m], colatitude and
    longitude [rad] and decimal year [yr] (all broadcast, shape (...))."""
    nmax = _check_nmax(nmax, coeffs)
    shape = np.broadcast_shapes(*(np.shape(a) for a in (r_m, colat_rad, lon_rad, decimal_year)))
    r, colat, lon, dy = _flat(shape, r_m, colat_rad, lon_rad, decimal_year)
    _check_finite(r_m=r, colat_rad=colat, lon_rad=lon)
    if np.any(r <= 0.0):
        raise ValueError("r_m must be positive")
    _check_years(dy, coeffs)
    out = np.empty((r.shape[0], 3))
    _igrf_geocentric_batch(r, colat, lon, dy, *coeffs[:3], nmax, out)
    return out.reshape((*shape, 3))


def igrf_potential(
    r_m: ArrayLike,
    colat_rad: ArrayLike,
    lon_rad: ArrayLike,
    decimal_year: ArrayLike,
    nmax: int | None = None,
    coeffs: MagModel = IGRF14,
) -> NDArray[np.float64]:
    """IGRF scalar potential V [T m], shape (...), with B = -grad V (same inputs as above)."""
    nmax = _check_nmax(nmax, coeffs)
    shape = np.broadcast_shapes(*(np.shape(a) for a in (r_m, colat_rad, lon_rad, decimal_year)))
    r, colat, lon, dy = _flat(shape, r_m, colat_rad, lon_rad, decimal_year)
    _check_finite(r_m=r, colat_rad=colat, lon_rad=lon)
    if np.any(r <= 0.0):
        raise ValueError("r_m must be positive")
    _check_years(dy, coeffs)
    out = np.empty(r.shape[0])
    _igrf_potential_batch(r, colat, lon, dy, *coeffs[:3], nmax, out)
    return out.reshape(shape)


def igrf_ned(
    lat_deg: ArrayLike,
    lon_deg: ArrayLike,
    alt_m: ArrayLike,
    decimal_year: ArrayLike,
    nmax: int | None = None,
    coeffs: MagModel = IGRF14,
) -> NDArray[np.float64]:
    """IGRF [B_north, B_east, B_down] [T], (..., 3), in the geodetic NED frame.

    lat_deg, lon_deg: WGS-84 geodetic latitude in [-90, 90] and longitude [deg]; alt_m:
    height above the ellipsoid [m]; decimal_year in [1900, 2030] [yr]; all broadcast (...).
    ``nmax`` truncates the expansion (default: all 13 degrees).
    """
    nmax = _check_nmax(nmax, coeffs)
    shape = np.broadcast_shapes(*(np.shape(a) for a in (lat_deg, lon_deg, alt_m, decimal_year)))
    lat, lon, alt, dy = _flat(shape, lat_deg, lon_deg, alt_m, decimal_year)
    _check_finite(lat_deg=lat, lon_deg=lon, alt_m=alt)
    if np.any(np.abs(lat) > 90.0):
        raise ValueError("lat_deg must lie in [-90, 90]")
    _check_years(dy, coeffs)
    out = np.empty((lat.shape[0], 3))
    _igrf_ned_batch(np.radians(lat), np.radians(lon), alt, dy, *coeffs[:3], nmax, out)
    return out.reshape((*shape, 3))


def dipole_moment_e(decimal_year: ArrayLike, coeffs: MagModel = IGRF14) -> NDArray[np.float64]:
    """Centred-dipole vector m = (g_1^1, h_1^1, g_1^0) [T] in ECEF, (..., 3).

    The dipole field is B = (a/r)^3 (3 (m . r_hat) r_hat - m); its magnetic moment is
    -4 pi a^3 m / mu0 [A m^2] (m points to the southern hemisphere: g_1^0 < 0).
    """
    dy_arr = np.asarray(decimal_year, dtype=np.float64)
    (dy,) = _flat(dy_arr.shape, dy_arr)
    _check_years(dy, coeffs)
    out = np.empty((dy.shape[0], 3))
    _dipole_moment_e_batch(dy, *coeffs[:3], out)
    return out.reshape((*dy_arr.shape, 3))


def mag_field_i(
    r_i: ArrayLike,
    jd_utc: ArrayLike,
    model: str = "igrf",
    nmax: int | None = None,
    coeffs: MagModel = IGRF14,
) -> NDArray[np.float64]:
    """Geomagnetic field B_i [T], (..., 3), in ECI at r_i [m] (..., 3) and jd_utc [day] (...).

    model: ``"igrf"`` (degree ``nmax``, default 13) or ``"dipole"`` (centred tilted dipole).
    The date must fall in 1900-2030. See :func:`mag_field_i_k` for the frame chain.
    """
    if not isinstance(model, str):
        raise ValueError(f"unknown magnetic model {model!r}; allowed: {sorted(MAG_MODELS)}")
    mode_code("magnetic model", model, MAG_MODELS)
    nmax = _check_nmax(nmax, coeffs)
    r = np.asarray(r_i, dtype=np.float64)
    if r.ndim == 0 or r.shape[-1] != 3:
        raise ValueError(f"r_i must have shape (..., 3), got {r.shape}")
    jd = np.asarray(jd_utc, dtype=np.float64)
    shape = np.broadcast_shapes(r.shape[:-1], jd.shape)
    r_flat = np.ascontiguousarray(np.broadcast_to(r, (*shape, 3))).reshape(-1, 3)
    (jd_flat,) = _flat(shape, jd)
    _check_finite(r_i=r_flat, jd_utc=jd_flat)
    if np.any(np.sum(r_flat * r_flat, axis=1) == 0.0):
        raise ValueError("r_i must be non-zero")
    _check_years(np.asarray(decimal_year(jd_flat), dtype=np.float64), coeffs)
    out = np.empty((r_flat.shape[0], 3))
    mag_field_i_batch(r_flat, jd_flat, MAG_MODELS[model], *coeffs[:3], nmax, out)
    return out.reshape((*shape, 3))
