#!/usr/bin/env python
"""Cost of one attitude-filter cycle (predict + update) per spacecraft: MEKF vs USQUE.

For N = 1 and N = 1024 spacecraft, prints the cost per spacecraft of

* ``ST``:  propagate (gyro) + one star-tracker update,
* ``2V``:  propagate + two vector updates (magnetometer and sun sensor),

measured two ways: the batch kernels called from Python (``*_b``, what the Python classes do,
including the call overhead) and the per-spacecraft kernels (``*_k``) called from an njit loop
with one work buffer (what the compiled environment step does). The ratio column is USQUE /
MEKF at the same N and path, measured side by side.

    python bench/bench_estimation.py [--seconds 1.0]
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import seconds_per_call  # noqa: E402  (bench/ helper)
from numba import njit

from cubesat_env.estimation import (
    USQUE_WORK_ROWS,
    WORK_ROWS,
    mekf_propagate_batch,
    mekf_propagate_k,
    mekf_update_star_tracker_batch,
    mekf_update_star_tracker_k,
    mekf_update_vector_batch,
    mekf_update_vector_k,
    usque_propagate_batch,
    usque_propagate_k,
    usque_update_star_tracker_batch,
    usque_update_star_tracker_k,
    usque_update_vector_batch,
    usque_update_vector_k,
)
from cubesat_env.rotations import prv_to_quat, quat_mul, quat_rotate

LAM, GRP_A, GRP_F = 1.0, 1.0, 4.0


def make_batch(n: int) -> dict[str, np.ndarray]:
    """n filters near their steady state with consistent measurements."""
    rng = np.random.default_rng(0)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = np.zeros((n, 6, 6))
    p[:, [0, 1, 2], [0, 1, 2]] = 1e-8
    p[:, [3, 4, 5], [3, 4, 5]] = 1e-12
    r_mag = np.tile([2e-5, -1e-5, 3e-5], (n, 1))
    r_sun = np.tile([0.6, 0.8, 0.0], (n, 1))
    return dict(
        q=q, beta=np.zeros((n, 3)), p=p, w=rng.normal(0, 1e-3, (n, 3)), dt=np.full(n, 0.1),
        sv=np.full((n, 3), 1e-4), su=np.full((n, 3), 1e-6),
        q_meas=quat_mul(q, prv_to_quat(rng.normal(0, 5e-5, (n, 3)))),
        r_cov=np.broadcast_to(np.diag([2.4e-9, 2.4e-9, 1.2e-7]), (n, 3, 3)).copy(),
        b_mag=quat_rotate(q, r_mag) + rng.normal(0, 1e-7, (n, 3)), r_mag=r_mag,
        s_mag=np.full((n, 3), 1e-7), b_sun=quat_rotate(q, r_sun), r_sun=r_sun,
        s_sun=np.full((n, 3), 1e-3), gate=np.full(n, np.inf), valid=np.ones(n, dtype=np.bool_),
        nis=np.empty(n), ok=np.empty(n, dtype=np.bool_))


def reset(d: dict[str, np.ndarray], d0: dict[str, np.ndarray]) -> None:
    for k in ("q", "beta", "p"):
        d[k][:] = d0[k]


@njit(cache=True)
def _inner_mekf(q, beta, p, w, dt, sv, su, q_meas, r_cov, b_mag, r_mag, s_mag, b_sun, r_sun,
                s_sun, vectors, reps):
    work = np.empty((WORK_ROWS, 6))
    for _ in range(reps):
        for n in range(q.shape[0]):
            mekf_propagate_k(q[n], beta[n], p[n], w[n], dt[n], sv[n], su[n], work)
            if vectors:
                mekf_update_vector_k(q[n], beta[n], p[n], b_mag[n], r_mag[n], s_mag[n], np.inf,
                                     work)
                mekf_update_vector_k(q[n], beta[n], p[n], b_sun[n], r_sun[n], s_sun[n], np.inf,
                                     work)
            else:
                mekf_update_star_tracker_k(q[n], beta[n], p[n], q_meas[n], r_cov[n], np.inf,
                                           work)


@njit(cache=True)
def _inner_usque(q, beta, p, w, dt, sv, su, q_meas, r_cov, b_mag, r_mag, s_mag, b_sun, r_sun,
                 s_sun, vectors, reps):
    work = np.empty((USQUE_WORK_ROWS, 6))
    for _ in range(reps):
        for n in range(q.shape[0]):
            usque_propagate_k(q[n], beta[n], p[n], w[n], dt[n], sv[n], su[n], LAM, GRP_A, GRP_F,
                              work)
            if vectors:
                usque_update_vector_k(q[n], beta[n], p[n], b_mag[n], r_mag[n], s_mag[n], LAM,
                                      GRP_A, GRP_F, np.inf, work)
                usque_update_vector_k(q[n], beta[n], p[n], b_sun[n], r_sun[n], s_sun[n], LAM,
                                      GRP_A, GRP_F, np.inf, work)
            else:
                usque_update_star_tracker_k(q[n], beta[n], p[n], q_meas[n], r_cov[n], GRP_A,
                                            GRP_F, np.inf, work)


def batch_mekf(d, vectors):
    mekf_propagate_batch(d["q"], d["beta"], d["p"], d["w"], d["dt"], d["sv"], d["su"], d["valid"])
    if vectors:
        mekf_update_vector_batch(d["q"], d["beta"], d["p"], d["b_mag"], d["r_mag"], d["s_mag"],
                             d["gate"], d["valid"], d["nis"])
        mekf_update_vector_batch(d["q"], d["beta"], d["p"], d["b_sun"], d["r_sun"], d["s_sun"],
                             d["gate"], d["valid"], d["nis"])
    else:
        mekf_update_star_tracker_batch(d["q"], d["beta"], d["p"], d["q_meas"], d["r_cov"],
                                   d["gate"], d["valid"], d["nis"])


def batch_usque(d, vectors):
    usque_propagate_batch(d["q"], d["beta"], d["p"], d["w"], d["dt"], d["sv"], d["su"], LAM, GRP_A,
                      GRP_F, d["valid"], d["ok"])
    if vectors:
        usque_update_vector_batch(d["q"], d["beta"], d["p"], d["b_mag"], d["r_mag"], d["s_mag"],
                              LAM, GRP_A, GRP_F, d["gate"], d["valid"], d["nis"])
        usque_update_vector_batch(d["q"], d["beta"], d["p"], d["b_sun"], d["r_sun"], d["s_sun"],
                              LAM, GRP_A, GRP_F, d["gate"], d["valid"], d["nis"])
    else:
        usque_update_star_tracker_batch(d["q"], d["beta"], d["p"], d["q_meas"], d["r_cov"], GRP_A,
                                    GRP_F, d["gate"], d["valid"], d["nis"])


def measure(n: int, seconds: float) -> dict[str, float]:
    """Seconds per spacecraft per cycle, keyed '<path>_<filter>_<case>'."""
    d0 = make_batch(n)
    d = {k: v.copy() for k, v in d0.items()}
    reps = max(1, 4096 // n)
    keys = ("q", "beta", "p", "w", "dt", "sv", "su", "q_meas", "r_cov", "b_mag", "r_mag",
            "s_mag", "b_sun", "r_sun", "s_sun")
    res = {}
    for case, vectors in (("ST", False), ("2V", True)):
        for name, batch_fn, inner_fn in (("mekf", batch_mekf, _inner_mekf),
                                         ("usque", batch_usque, _inner_usque)):
            reset(d, d0)
            res[f"batch_{name}_{case}"] = seconds_per_call(
                lambda b=batch_fn, v=vectors: b(d, v), seconds) / n
            reset(d, d0)
            res[f"inner_{name}_{case}"] = seconds_per_call(
                lambda f=inner_fn, v=vectors: f(*(d[k] for k in keys), v, reps),
                seconds) / (n * reps)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=1.0, help="timing budget per measurement")
    args = ap.parse_args()
    print("cost per spacecraft of one predict + update cycle [ns]; ratio = USQUE / MEKF")
    print(f"{'N':>5} {'path':<26} {'case':<5} {'MEKF':>8} {'USQUE':>8} {'ratio':>7}")
    for n in (1, 1024):
        res = measure(n, args.seconds)
        for path, label in (("batch", "batch kernels from Python"),
                            ("inner", "kernels in an njit loop")):
            for case in ("ST", "2V"):
                tm = res[f"{path}_mekf_{case}"] * 1e9
                tu = res[f"{path}_usque_{case}"] * 1e9
                print(f"{n:>5} {label:<26} {case:<5} {tm:>8,.0f} {tu:>8,.0f} {tu / tm:>6.1f}x")
    print("ST: propagate + star-tracker update; 2V: propagate + magnetometer + sun updates")


if __name__ == "__main__":
    main()
