#!/usr/bin/env python
"""Cost per solve of the static attitude-determination methods, as ratios to TRIAD.

For each method (TRIAD, Davenport q-method, QUEST, SVD) prints the time per solve of
  * the public function at N = 1 (validation + call from Python),
  * the compiled batch loop at N = 1 (one call from Python, no validation),
  * the compiled batch loop at N = 1024 (per solve; what the batched environment step sees),
each with its ratio to TRIAD. TRIAD uses the first two of the vectors.

    python bench/bench_determination.py [--seconds 1.0] [--vectors 3]
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import seconds_per_call  # noqa: E402  (bench/ helper)

from cubesat_env import determination as D
from cubesat_env import rotations as R


def make_problems(n: int, n_vec: int, seed: int = 0):
    """N noisy problems (0.01 rad) with n_vec random directions and random weights."""
    rng = np.random.default_rng(seed)
    q = R.quat_normalize(rng.normal(size=(n, 4)))
    r = rng.normal(size=(n, n_vec, 3))
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    b = np.einsum("nij,nkj->nki", R.quat_to_dcm(q), r) + 0.01 * rng.normal(size=(n, n_vec, 3))
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    w = rng.uniform(0.5, 1.0, size=(n, n_vec))
    return b, r, w


def calls(name: str, b, r, w):
    """(public call, compiled batch call) closures for one method."""
    n = b.shape[0]
    out = np.empty((n, 4))
    status = np.empty(n, dtype=np.int64)
    if name == "triad":
        b1, b2 = np.ascontiguousarray(b[:, 0]), np.ascontiguousarray(b[:, 1])
        r1, r2 = np.ascontiguousarray(r[:, 0]), np.ascontiguousarray(r[:, 1])
        return (lambda: D.triad(b1, b2, r1, r2),
                lambda: D._triad_batch(b1, b2, r1, r2, out, status))
    code = D.METHODS[name]
    return (lambda: D.determine(name, b, r, w),
            lambda: D._determine_batch(code, b, r, w, out, status))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=1.0, help="timing budget per measurement")
    ap.add_argument("--vectors", type=int, default=3, help="observations per problem (>= 2)")
    args = ap.parse_args()
    if args.vectors < 2:
        ap.error("--vectors must be >= 2")
    one = make_problems(1, args.vectors)
    many = make_problems(1024, args.vectors)
    rows = {}
    for name in ("triad", "davenport", "quest", "svd"):
        pub1, ker1 = calls(name, *one)
        _, ker_n = calls(name, *many)
        rows[name] = (seconds_per_call(pub1, args.seconds), seconds_per_call(ker1, args.seconds),
                      seconds_per_call(ker_n, args.seconds) / 1024)
    ref = rows["triad"]
    print(f"{args.vectors} vectors per problem (TRIAD: the first two); us per solve, "
          "(ratio to TRIAD)")
    print(f"{'method':>10} {'public N=1':>20} {'compiled N=1':>20} {'compiled N=1024':>20}")
    for name, t in rows.items():
        cells = [f"{1e6 * x:8.3f} ({x / x0:5.1f}x)" for x, x0 in zip(t, ref)]
        print(f"{name:>10} " + " ".join(f"{c:>20}" for c in cells))


if __name__ == "__main__":
    main()
