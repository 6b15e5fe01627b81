"""Static attitude determination against the truth and an independent Wahba optimum.

References independent of the code under test: the true attitude of noiseless data; the Wahba
optimum from numpy.linalg.svd of B = sum w b r^T (Markley 1988) and the loss evaluated here
with numpy; Davenport's K from the rotations module's Omega/Gamma matrices; numpy's eigvalsh;
a Monte Carlo of the QUEST measurement model for the covariance.

Tolerances [rad]: 1e-9 on attitudes (the acceptance figure; float64 solvers reach ~1e-14);
covariance within 10% of its norm (Monte Carlo sampling error ~1% with 20,000 cases). Tighter
ones are multiples of EPS scaled by the conditioning: an attitude from B is sensitive to a
rounding of B as ``1 / gap`` (gap of the two largest eigenvalues of K / sum w, numpy's
eigvalsh), so ``k EPS / gap``; sums of n products of unit vectors round to ``~n EPS``.
"""

import numpy as np
import pytest

from cubesat_env import determination as D
from cubesat_env import rotations as R

ATT_TOL_RAD = 1e-9
EPS = np.finfo(float).eps
SOLVERS = {"davenport": D.davenport, "quest": D.quest, "svd": D.svd_method}


def unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def q_angle(p, q):
    """Angle [rad] of the rotation between two attitudes (sign-insensitive)."""
    return R.quat_angle(R.quat_error(p, q))


def random_truth(rng, n_cases):
    """Random attitudes; a quarter within 1e-6 of 180 deg (q0 in [0, 1e-6]), and some exactly."""
    q = unit(rng.normal(size=(n_cases, 4)))
    q[q[:, 0] < 0] *= -1
    m = n_cases // 4
    if m < 7:
        return q
    q[:m, 0] = rng.uniform(0.0, 1e-6, m)
    q[:m, 1:] = unit(q[:m, 1:]) * np.sqrt(1.0 - q[:m, :1] ** 2)
    q[m : m + 6, 0] = 0.0  # exactly 180 deg about x, y, z, and about random axes
    q[m : m + 3, 1:] = np.eye(3)
    q[m + 3 : m + 6, 1:] = unit(q[m + 3 : m + 6, 1:])
    q[m + 6, :] = [1.0, 0.0, 0.0, 0.0]
    return q


def numpy_wahba_dcm(b, r, w):
    """Independent Wahba optimum dcm_bi (N, 3, 3): SVD of B = sum w b r^T (Markley 1988)."""
    bmat = np.einsum("nk,nki,nkj->nij", w, unit(b), unit(r))
    u, _, vt = np.linalg.svd(bmat)
    d = np.linalg.det(u) * np.linalg.det(vt)
    u[:, :, 2] *= d[:, None]
    return u @ vt


def dcm_angle(a, c):
    """Rotation angle [rad] of a c^T, robust near 0 (atan2 of the skew and trace parts)."""
    e = a @ np.swapaxes(c, -1, -2)
    s = 0.5 * np.stack([e[..., 2, 1] - e[..., 1, 2], e[..., 0, 2] - e[..., 2, 0],
                        e[..., 1, 0] - e[..., 0, 1]], axis=-1)
    return np.arctan2(np.linalg.norm(s, axis=-1), 0.5 * (np.trace(e, axis1=-2, axis2=-1) - 1))


def numpy_loss(a, b, r, w):
    """Wahba loss 0.5 sum w |b - A r|^2 for dcm_bi a (N, 3, 3), numpy only."""
    res = unit(b) - np.einsum("nij,nkj->nki", a, unit(r))
    return 0.5 * np.einsum("nk,nki,nki->n", w, res, res)


def noiseless_case(rng, n_cases, n_vec):
    q = random_truth(rng, n_cases)
    r = unit(rng.normal(size=(n_cases, n_vec, 3)))
    b = np.einsum("nij,nkj->nki", R.quat_to_dcm(q), r)
    w = 10.0 ** rng.uniform(-2.0, 0.0, size=(n_cases, n_vec))
    return q, b, r, w


def noisy_b(rng, b, sigma):
    """QUEST measurement model: b + perpendicular noise of per-axis sigma, renormalised."""
    g = rng.normal(size=b.shape)
    g -= np.sum(g * b, axis=-1, keepdims=True) * b
    return unit(b + sigma[..., None] * g)


# --------------------------------------------------------------------------------------------


def test_k_matrix_is_minus_sum_omega_b_gamma_r():
    rng = np.random.default_rng(1)
    q, b, r, w = noiseless_case(rng, 200, 4)
    b = noisy_b(rng, b, np.full(w.shape, 0.05))
    k = D.davenport_matrix(b, r, w)
    ref = -np.einsum("nk,nkij,nkjl->nil", w, R.omega_matrix(b), R.gamma_matrix(r))
    # each entry: a sum over 4 vectors of w times 2-3 products of unit components
    assert np.abs(k - ref).max() < 16 * EPS * w.sum(-1).max()
    # noiseless: K q_bi = (sum w) q_bi
    q0, b0, r0, w0 = noiseless_case(np.random.default_rng(2), 200, 3)
    k0 = D.davenport_matrix(b0, r0, w0)
    lhs = np.einsum("nij,nj->ni", k0, q0)
    assert np.abs(lhs - w0.sum(-1)[:, None] * q0).max() < 16 * EPS * w0.sum(-1).max()


@pytest.mark.parametrize("n_vec", [2, 3, 4, 5, 6])
def test_noiseless_recovers_true_attitude(n_vec):
    """1000 cases per vector count, a quarter within 1e-6 of 180 deg, some exactly 180 deg."""
    q, b, r, w = noiseless_case(np.random.default_rng(10 + n_vec), 1000, n_vec)
    results = {name: f(b, r, w) for name, f in SOLVERS.items()}
    results["triad"] = D.triad(b[:, 0], b[:, 1], r[:, 0], r[:, 1])
    for name, q_est in results.items():
        assert np.all(np.isfinite(q_est)), name
        assert np.all(q_est[:, 0] >= 0.0), name
        assert np.abs(np.linalg.norm(q_est, axis=1) - 1.0).max() < 8 * EPS, name  # q / |q|
        err = q_angle(q_est, q)
        assert err.max() < ATT_TOL_RAD, (name, err.max())


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("q0", [0.0, 1e-12, 1e-6])
def test_quest_exactly_and_nearly_180_deg_about_each_axis(axis, q0):
    q = np.zeros(4)
    q[0] = q0
    q[axis + 1] = np.sqrt(1.0 - q0 * q0)
    rng = np.random.default_rng(axis)
    for n_vec in (2, 3):
        r = unit(rng.normal(size=(n_vec, 3)))
        b = R.quat_rotate(q, r)
        for name, f in SOLVERS.items():
            q_est = f(b, r, np.ones(n_vec))
            assert np.all(np.isfinite(q_est)), name
            assert q_angle(q_est, q) < ATT_TOL_RAD, name
        # axis-aligned observations as well (b = r for the observation along the axis)
        r = np.eye(3)[[axis, (axis + 1) % 3]]
        assert q_angle(D.quest(R.quat_rotate(q, r), r), q) < ATT_TOL_RAD


def test_plain_gibbs_vector_fails_near_180_deg_where_quest_does_not():
    """Control: without sequential rotations the CRP solution (seed 002 12.3) loses accuracy."""
    q = unit(np.array([1e-9, 0.3, -0.8, 0.5]))
    r = unit(np.random.default_rng(5).normal(size=(3, 3)))
    b = R.quat_rotate(q, r)
    bmat = np.einsum("ki,kj->ij", b, r) / 3.0
    sig, s = np.trace(bmat), bmat + bmat.T
    z = np.array([bmat[1, 2] - bmat[2, 1], bmat[2, 0] - bmat[0, 2], bmat[0, 1] - bmat[1, 0]])
    crp = np.linalg.solve((1.0 + sig) * np.eye(3) - s, z)  # lambda_max = 1 exactly here
    q_crp = np.concatenate([[1.0], crp]) / np.sqrt(1.0 + crp @ crp)
    assert q_angle(q_crp, q) > 1e-8
    gap = np.diff(np.linalg.eigvalsh(D.davenport_matrix(b, r, np.full(3, 1 / 3))))[-1]
    assert q_angle(D.quest(b, r), q) < 64 * EPS / gap  # ~2e-15 rad here


def test_quest_lambda_is_largest_eigenvalue():
    rng = np.random.default_rng(3)
    for n_vec in (2, 3, 6):
        q, b, r, w = noiseless_case(rng, 300, n_vec)
        b = noisy_b(rng, b, 10.0 ** rng.uniform(-4, -0.5, size=w.shape))
        k = D.davenport_matrix(b, r, w / w.sum(-1, keepdims=True))
        ev = np.linalg.eigvalsh(k)
        lam_ref, gap = ev[:, -1], ev[:, -1] - ev[:, -2]
        bmat = np.einsum("nk,nki,nkj->nij", w / w.sum(-1, keepdims=True), b, r)
        lam = np.array([D.quest_lambda_k(m) for m in bmat])
        # eigvalsh: a few EPS |K| (|K| <= 1); Newton on the quartic: the rounding of f (a few
        # EPS) over f'(lambda_1) = prod_j (lambda_1 - lambda_j) (near-parallel pairs: ~4 gap)
        fp = np.prod(lam_ref[:, None] - ev[:, :3], axis=1)
        assert np.all(np.abs(lam - lam_ref) < 32 * EPS + 16 * EPS / fp), gap.min()


@pytest.mark.parametrize("n_vec", [2, 3, 4, 6])
def test_noisy_solvers_reach_the_wahba_optimum(n_vec):
    """Noise 1e-4 to 0.3 rad per vector; truths include the near-180-degree set."""
    rng = np.random.default_rng(20 + n_vec)
    q, b, r, w = noiseless_case(rng, 1000, n_vec)
    b = noisy_b(rng, b, 10.0 ** rng.uniform(-4, -0.5, size=w.shape))
    a_opt = numpy_wahba_dcm(b, r, w)
    loss_opt = numpy_loss(a_opt, b, r, w)
    loss_triad = numpy_loss(R.quat_to_dcm(D.triad(b[:, 0], b[:, 1], r[:, 0], r[:, 1])), b, r, w)
    for name, f in SOLVERS.items():
        a = R.quat_to_dcm(f(b, r, w))
        assert dcm_angle(a, a_opt).max() < ATT_TOL_RAD, name
        loss = numpy_loss(a, b, r, w)
        # the losses themselves round to ~n EPS relative (1e-12 = 4500 EPS); an attitude error
        # e raises the loss only by ~e^2 (1e-18 at the 1e-9 bound)
        assert np.all(loss <= loss_opt * (1 + 1e-12) + 1e-16), name
        assert np.all(loss <= loss_triad * (1 + 1e-12) + 1e-16), name
    # the library's loss agrees with the one computed here
    q_est = D.quest(b, r, w)
    assert np.allclose(D.wahba_loss(q_est, b, r, w), loss_opt, rtol=1e-9, atol=1e-16)
    # and TRIAD is really worse somewhere (the comparison above is not vacuous)
    if n_vec > 2:
        assert np.median(loss_triad / loss_opt) > 1.01


def cone_case(rng, n_cases, n_vec, deg, unequal, noise):
    """Observations within a cone: the first on a random axis, the others ``deg`` from it at
    random azimuths (n_vec = 2: a pair ``deg`` apart); weights 1 or 10^U(-2, 0); noise 1 % of
    the separation (so the geometry stays near-parallel) or none."""
    th = np.radians(deg)
    q = unit(rng.normal(size=(n_cases, 4)))
    axis = unit(rng.normal(size=(n_cases, 3)))
    e1 = unit(np.cross(axis, rng.normal(size=(n_cases, 3))))
    e2 = np.cross(axis, e1)
    phi = rng.uniform(0.0, 2.0 * np.pi, size=(n_cases, n_vec, 1))
    r = np.cos(th) * axis[:, None] + np.sin(th) * (np.cos(phi) * e1[:, None]
                                                   + np.sin(phi) * e2[:, None])
    r[:, 0] = axis
    b = np.einsum("nij,nkj->nki", R.quat_to_dcm(q), r)
    w = np.ones((n_cases, n_vec))
    if unequal:
        w = 10.0 ** rng.uniform(-2.0, 0.0, size=w.shape)
    if noise:
        b = noisy_b(rng, b, np.full(w.shape, 1e-2 * th))
    return b, r, w


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("unequal", [False, True])
@pytest.mark.parametrize("n_vec", [2, 4])
def test_near_parallel_observations_quest_as_accurate_as_q_method(n_vec, unequal, noise):
    """Separations 1e-3 deg to 90 deg against numpy's SVD optimum (Markley 1988).

    Every method that goes through B (q-method, SVD, QUEST) can resolve the rotation about the
    common direction only to ``~eps / gap`` (Davis-Kahan: a perturbation of K of a few eps
    turns its top eigenvector by ||E|| / gap), gap = lambda_1 - lambda_2 of K / sum w,
    ~theta^2 / 2 for an equal pair theta apart (1.5e-10 at 1e-3 deg). Bound ``64 eps / gap``:
    the q-method and numpy's SVD (the reference, error of the same form) measure up to ~24
    eps / gap together (at 90 deg, where the angle evaluation's own few eps dominate), 5-8
    below 1 deg. Before the fix QUEST was 7 deg off at 0.01 deg (error ~eps / gap^2).
    """
    rng = np.random.default_rng(100 + 10 * n_vec + 2 * unequal + noise)
    for deg in (1e-3, 3e-3, 1e-2, 3e-2, 0.1, 1.0, 10.0, 90.0):
        b, r, w = cone_case(rng, 300, n_vec, deg, unequal, noise)
        ev = np.linalg.eigvalsh(D.davenport_matrix(b, r, w / w.sum(-1, keepdims=True)))
        gap = ev[:, -1] - ev[:, -2]
        a_ref = numpy_wahba_dcm(b, r, w)
        for name, f in SOLVERS.items():
            err = dcm_angle(R.quat_to_dcm(f(b, r, w)), a_ref)
            ratio = err * gap / np.finfo(float).eps
            assert ratio.max() < 64.0, (name, deg, ratio.max(), err.max())


def test_quest_certifies_the_largest_root():
    """A Newton iterate that jumped a (rounded) near-double top root onto a lower one is caught.

    B = diag(0.5, 0.25 + d, -0.25) (det < 0: contradictory data) gives K the eigenvalues
    0.5 + d, 0.5 - d, d, -1 - d (Markley: +-s1 +-s2 +-s3 with the sign of det B); the quartic's
    coefficients a = sigma^2 - tr adj S, b = sigma^2 + z.z are formed here with numpy.
    """
    for d in (1e-3, 1e-9):
        bmat = np.diag([0.5, 0.25 + d, -0.25])
        s = bmat + bmat.T
        sig = np.trace(bmat)
        kappa = np.trace(np.linalg.inv(s) * np.linalg.det(s))  # tr adj S
        a, bb = sig**2 - kappa, sig**2  # z = 0
        ev = np.linalg.eigvalsh(_k_matrix(bmat))
        assert np.allclose(ev, [-1 - d, d, 0.5 - d, 0.5 + d], rtol=0, atol=16 * EPS)
        fp = [np.prod(lam - np.delete(ev, i)) for i, lam in enumerate(ev)]
        assert D._quest_top_root_k(ev[3], fp[3], a, bb)
        assert not D._quest_top_root_k(ev[1], fp[1], a, bb)  # the third root: fp > 0 too
        assert fp[1] > 0.0
        assert not D._quest_top_root_k(ev[2], fp[2], a, bb)  # fp < 0
    # and on data the kernel falls back for (double top root) it still solves the problem
    b, r = np.eye(3), np.diag([1.0, 1.0, -1.0])  # b_3 = -r_3: no rotation fits all three
    assert np.all(np.isfinite(D.quest(b, r)))


def _k_matrix(bmat):
    k = np.empty((4, 4))
    D.davenport_matrix_k(bmat, k)
    return k


def test_triad_matches_the_first_vector_exactly():
    rng = np.random.default_rng(4)
    q, b, r, _ = noiseless_case(rng, 500, 2)
    b = noisy_b(rng, b, np.full((500, 2), 0.05))
    q_est = D.triad(b[:, 0], b[:, 1], r[:, 0], r[:, 1])
    # dcm -> quaternion -> rotation of a unit vector: a few EPS per step
    assert np.abs(R.quat_rotate(q_est, r[:, 0]) - b[:, 0]).max() < 32 * EPS


@pytest.mark.parametrize("sigmas", [(1e-3, 1e-3, 1e-3), (1e-3, 3e-3, 0.5e-3)])
def test_quest_covariance_matches_monte_carlo(sigmas):
    """20,000 noisy 3-vector cases, QUEST with w = sigma^-2; sample covariance of 2 q_err_v."""
    rng = np.random.default_rng(7)
    n_mc = 20_000
    q = unit(rng.normal(size=4))
    r = unit(np.array([[1.0, 0.2, 0.1], [0.1, 1.0, -0.3], [0.4, -0.2, 1.0]]))
    b_true = R.quat_rotate(q, r)
    sigma = np.array(sigmas)
    b = noisy_b(rng, np.broadcast_to(b_true, (n_mc, 3, 3)), np.broadcast_to(sigma, (n_mc, 3)))
    q_est = D.quest(b, r, sigma**-2)
    dtheta = 2.0 * R.quat_error(q_est, q)[:, 1:]
    cov_mc = dtheta.T @ dtheta / n_mc
    p = D.quest_covariance(b_true, sigma)
    assert np.abs(cov_mc - p).max() / np.linalg.norm(p) < 0.10
    assert np.all(np.abs(dtheta.mean(0)) < 4.0 * np.sqrt(np.diag(p) / n_mc))
    # with the measured directions instead of the true ones: second-order difference
    p_meas = D.quest_covariance(b[:100], sigma)
    assert np.abs(p_meas - p).max() / np.linalg.norm(p) < 0.02


def test_quest_covariance_two_perpendicular_vectors_analytic():
    sx, sy = 1e-3, 4e-3
    p = D.quest_covariance(np.array([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0]]), [sx, sy])
    # M = sx^-2 (I - x x^T) + sy^-2 (I - y y^T) = diag(sy^-2, sx^-2, sx^-2 + sy^-2)
    ref = np.diag([sy**2, sx**2, 1.0 / (sx**-2 + sy**-2)])
    # 3x3 inverse of a matrix with condition number 16: k EPS cond relative
    assert np.abs(p - ref).max() < 16 * 16 * EPS * np.abs(ref).max()
    assert np.allclose(D.quest_covariance(np.array([[1.0, 0, 0], [0, 1.0, 0]]), 2e-3),
                       np.diag([4e-6, 4e-6, 2e-6]), rtol=64 * EPS, atol=0)  # cond 2


def test_batching_and_broadcasting():
    rng = np.random.default_rng(8)
    q, b, r, w = noiseless_case(rng, 24, 3)
    b = noisy_b(rng, b, np.full(w.shape, 0.01))
    r_shared = r[0]
    b_shared = np.einsum("nij,kj->nki", R.quat_to_dcm(q), r_shared)
    for name, f in SOLVERS.items():
        batch = f(b, r, w)
        single = np.array([f(b[k], r[k], w[k]) for k in range(24)])
        assert np.array_equal(batch, single), name
        assert f(b[0], r[0], w[0]).shape == (4,)
        assert f(b.reshape(2, 12, 3, 3), r.reshape(2, 12, 3, 3), w.reshape(2, 12, 3)).shape \
            == (2, 12, 4)
        # one reference catalogue and one weight vector for the whole batch; w defaults to 1
        assert q_angle(f(b_shared, r_shared, w[0]), q).max() < ATT_TOL_RAD
        assert np.array_equal(f(b, r), f(b, r, np.ones(3)))
        assert np.array_equal(D.determine(name, b, r, w), batch)
    t = D.triad(b[:, 0], b[:, 1], r[:, 0], r[:, 1])
    assert np.array_equal(D.determine("triad", b, r, w), t)
    assert D.triad(b[0, 0], b[0, 1], r[0, 0], r[0, 1]).shape == (4,)


def test_magnitudes_do_not_matter():
    """Raw magnetometer (tesla) and sun (unnormalised) vectors give the same attitude."""
    rng = np.random.default_rng(9)
    q, b, r, w = noiseless_case(rng, 200, 3)
    b = noisy_b(rng, b, np.full(w.shape, 0.01))
    scale_b = 10.0 ** rng.uniform(-6, 3, size=(200, 3, 1))
    scale_r = 10.0 ** rng.uniform(-6, 3, size=(200, 3, 1))
    # normalising a scaled vector differs from the unscaled one by ~EPS per component, which
    # moves an attitude from B by ~EPS / gap (gap down to ~1e-3 with weights 0.01-1); the
    # solvers' own rounding is of the same form (see the near-parallel test): 64 EPS / gap
    gap = np.diff(np.linalg.eigvalsh(D.davenport_matrix(b, r, w / w.sum(-1, keepdims=True))))
    tol = 64 * EPS / gap[:, -1]
    for f in SOLVERS.values():
        err = q_angle(f(b * scale_b, r * scale_r, w), f(b, r, w))
        assert np.all(err < tol), (err / tol).max()
    t1 = D.triad(b[:, 0], b[:, 1], r[:, 0], r[:, 1])
    t2 = D.triad(1e-5 * b[:, 0], 3.0 * b[:, 1], 7e3 * r[:, 0], r[:, 1])
    # TRIAD's conditioning is 1 / sin(angle between b1 and b2), not 1 / gap
    sin12 = np.linalg.norm(np.cross(unit(b[:, 0]), unit(b[:, 1])), axis=-1)
    assert np.all(q_angle(t1, t2) < 64 * EPS / sin12)


def test_kernels_skip_zero_weights_and_report_status():
    rng = np.random.default_rng(11)
    q, b, r, w = noiseless_case(rng, 1, 4)
    b, r, w = b[0], r[0], w[0]
    b_bad, r_bad, w_bad = b.copy(), r.copy(), w.copy()
    b_bad[2], w_bad[2] = np.nan, 0.0  # an absent sensor
    out = np.empty(4)
    for code in range(4):
        assert D.determine_k(code, b_bad, r_bad, w_bad, out) == D.STATUS_OK
        keep = [0, 1, 3]
        ref = np.empty(4)
        D.determine_k(code, b[keep], r[keep], w[keep], ref)
        assert np.array_equal(out, ref)  # the same sums in the same order: bit-identical
    par = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -2.0], [0.0, 1e-8, 1.0]])
    cases = [
        (par, r[:3], np.ones(3), D.STATUS_PARALLEL_BODY),
        (b[:3], par, np.ones(3), D.STATUS_PARALLEL_REF),
        (b[:3], r[:3], np.array([1.0, 0.0, -1.0]), D.STATUS_FEW_VECTORS),
        (b[:3], r[:3], np.array([1.0, np.nan, 1.0]), D.STATUS_NONFINITE),
        (np.vstack([b[0], np.zeros(3), b[2]]), r[:3], np.ones(3), D.STATUS_ZERO_VECTOR),
    ]
    for bb, rr, ww, status in cases:
        for code in range(4):
            assert D.determine_k(code, bb, rr, ww, out) == status, (code, status)
            assert np.all(np.isnan(out))
    cov = np.empty((3, 3))
    assert D.quest_covariance_k(par, np.ones(3), cov) == D.STATUS_PARALLEL_BODY
    assert D.quest_covariance_k(b, np.array([1e-3, np.inf, 0.0, 2e-3]), cov) == D.STATUS_OK


# ---- public validation --------------------------------------------------------------------
GOOD_B = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def _rot(v):
    return R.quat_rotate(unit(np.array([0.3, 0.1, -0.5, 0.8])), v)


@pytest.mark.parametrize("sin_angle, raises", [(0.0, True), (1e-7, True), (1e-5, False)])
def test_triad_parallel_threshold(sin_angle, raises):
    v2 = np.array([np.sqrt(1.0 - sin_angle**2), sin_angle, 0.0])
    for pair, which in (((GOOD_B[0], v2, GOOD_B[0], GOOD_B[1]), "body"),
                        ((GOOD_B[0], GOOD_B[1], GOOD_B[0], v2), "reference")):
        if raises:
            with pytest.raises(ValueError, match=f"{which} vectors are parallel"):
                D.triad(*pair)
        else:
            assert np.all(np.isfinite(D.triad(*pair)))
    with pytest.raises(ValueError, match="body vectors are parallel"):
        D.triad(GOOD_B[0], -3.0 * GOOD_B[0], GOOD_B[0], GOOD_B[1])


@pytest.mark.parametrize("name", ["davenport", "quest", "svd"])
def test_wahba_solvers_reject_degenerate_input(name):
    f = SOLVERS[name]
    r = _rot(GOOD_B)
    par = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -2.0], [0.0, 1e-8, 1.0]])
    with pytest.raises(ValueError, match="body vectors are parallel"):
        f(par, r)
    with pytest.raises(ValueError, match="reference vectors are parallel"):
        f(r, par)
    with pytest.raises(ValueError, match="at least 2 vectors"):
        f(GOOD_B[:1], r[:1])
    with pytest.raises(ValueError, match="must be > 0"):
        f(GOOD_B, r, [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="must be > 0"):
        f(GOOD_B, r, [1.0, -1.0, 1.0])
    for bad in (np.nan, np.inf):
        b = GOOD_B.copy()
        b[1, 2] = bad
        with pytest.raises(ValueError, match="non-finite"):
            f(b, r)
        with pytest.raises(ValueError, match="non-finite"):
            f(r, b)
        with pytest.raises(ValueError, match="non-finite"):
            f(GOOD_B, r, [1.0, bad, 1.0])
    with pytest.raises(ValueError, match="zero-length"):
        f(np.vstack([GOOD_B[:2], np.zeros(3)]), r)
    with pytest.raises(ValueError, match="b has 3 vectors but r has 2"):
        f(GOOD_B, r[:2])
    with pytest.raises(ValueError, match=r"w must have shape \(\.\.\., 3\)"):
        f(GOOD_B, r, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., n, 3\)"):
        f(GOOD_B[:, :2], r[:, :2])
    with pytest.raises(ValueError, match="do not broadcast"):
        f(np.tile(GOOD_B, (2, 1, 1)), np.tile(r, (3, 1, 1)))
    # one bad problem in a batch is named
    batch_b = np.tile(GOOD_B, (5, 1, 1))
    batch_b[3] = par
    with pytest.raises(ValueError, match="problem 3 of the flattened batch"):
        f(batch_b, r)


def test_triad_and_covariance_reject_bad_input():
    with pytest.raises(ValueError, match="non-finite"):
        D.triad(GOOD_B[0], [np.nan, 0, 1], GOOD_B[0], GOOD_B[1])
    with pytest.raises(ValueError, match="zero-length"):
        D.triad(GOOD_B[0], GOOD_B[1], np.zeros(3), GOOD_B[1])
    with pytest.raises(ValueError, match=r"b2 must have shape \(\.\.\., 3\)"):
        D.triad(GOOD_B[0], GOOD_B[1, :2], GOOD_B[0], GOOD_B[1])
    with pytest.raises(ValueError, match="do not broadcast"):
        D.triad(np.ones((2, 3)), np.ones((3, 3)), GOOD_B[0], GOOD_B[1])
    with pytest.raises(ValueError, match="sigma must be > 0"):
        D.quest_covariance(GOOD_B, [1e-3, 0.0, 1e-3])
    with pytest.raises(ValueError, match="non-finite"):
        D.quest_covariance(GOOD_B, [1e-3, np.inf, 1e-3])
    with pytest.raises(ValueError, match="body vectors are parallel"):
        D.quest_covariance(np.array([[0, 0, 1.0], [0, 0, -1.0]]), 1e-3)
    with pytest.raises(ValueError, match="at least 2 vectors"):
        D.quest_covariance(GOOD_B[:1], 1e-3)
    with pytest.raises(ValueError, match="unknown method"):
        D.determine("foam", GOOD_B, GOOD_B)
