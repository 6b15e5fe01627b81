"""Monte Carlo consistency of the MEKF and USQUE on the coupled simulator with the real sensor
models (cubesat_env.estimation.montecarlo.acceptance_scenario: 500 km, i = 51.6 deg, Sun in
the orbit plane so each orbit has a 36-min eclipse; inertially pointed, torque-free).

Tests (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4): the run-averaged NEES of a consistent
filter is chi2(6 N)/N at every step, so it lies inside the two-sided 95 % bounds at ~95 % of
the steps (steps are correlated, hence a margin below 0.95); every error component lies
inside +-3 sigma 99.73 % of the time (required: >= 98 %); the gyro bias ends inside its
3 sigma in >= 98 % of the runs with sigma far below its turn-on value. The default run uses
10 runs x 1000 s (about 0.3 s); the acceptance runs (100 runs x 1 orbit, 3 sensor sets x
2 filters in one compiled loop, ~20 s) are marked slow."""

import math

import numpy as np
import pytest

from cubesat_env.estimation import chi2_bounds
from cubesat_env.estimation import montecarlo as M

SPECS = [M.FilterSpec("mekf", M.USE_STAR_TRACKER), M.FilterSpec("mekf", M.USE_MAG | M.USE_SUN),
         M.FilterSpec("usque", M.USE_STAR_TRACKER),
         M.FilterSpec("usque", M.USE_MAG | M.USE_SUN),
         M.FilterSpec("mekf", M.USE_MAG | M.USE_HORIZON),
         M.FilterSpec("usque", M.USE_MAG | M.USE_HORIZON)]
NAMES = ["MEKF gyro+ST", "MEKF gyro+mag+sun", "USQUE gyro+ST", "USQUE gyro+mag+sun",
         "MEKF gyro+mag+horizon", "USQUE gyro+mag+horizon"]
BIAS_STD = 1e-3  # turn-on bias std [rad/s] (and the filters' P0 bias block)


def run(n_runs, duration_s, seed=0, **kw):
    scn = M.acceptance_scenario(n_runs, duration_s, seed=seed, bias_std_rad_s=BIAS_STD, **kw)
    return scn, M.run_monte_carlo(scn, SPECS)


@pytest.fixture(scope="module")
def short():
    return run(10, 1000.0)


def check_consistency(res, f, min_frac_in_bounds, mean_tol):
    n = res.n_runs
    lo, hi = chi2_bounds(6, n)
    loa, hia = chi2_bounds(3, n)
    frac = np.mean((res.nees[f] >= lo) & (res.nees[f] <= hi))
    frac_att = np.mean((res.nees_att[f] >= loa) & (res.nees_att[f] <= hia))
    assert res.ok[f].all()
    assert frac >= min_frac_in_bounds, (NAMES[f], frac)
    assert frac_att >= min_frac_in_bounds, (NAMES[f], frac_att)
    assert abs(res.nees[f].mean() - 6.0) < mean_tol, (NAMES[f], res.nees[f].mean())
    inside = res.inside_3sigma[f]
    assert np.all((inside >= 0.98) & (inside <= 1.0)), (NAMES[f], inside)
    # gyro bias: final error inside 3 sigma, sigma well below the turn-on spread
    fe, fs = res.final_err[f][:, 3:], res.final_sigma[f][:, 3:]
    assert np.mean(np.abs(fe) <= 3.0 * fs) >= 0.98, NAMES[f]
    assert np.all(fs < 0.1 * BIAS_STD), (NAMES[f], fs.max())
    return frac, frac_att, inside


@pytest.mark.parametrize("f", range(len(SPECS)), ids=NAMES)
def test_short_monte_carlo_is_consistent(short, f):
    """10 runs x 1000 s: >= 88 % of the steps inside the 95 % NEES bounds (6 and 3 dof; seeds
    0-5 gave 0.92-0.97), time-mean NEES within 0.6 of 6, 3-sigma containment >= 98 % per axis."""
    _, res = short
    check_consistency(res, f, 0.88, 0.6)


def test_usque_equals_mekf_for_small_errors(short):
    """With 1-degree initial errors both filters are in their linear regime: the run-averaged
    NEES agree within 5 % at every step and within 1 % after the first 10 s (the two are
    different code paths: sigma points and GRPs vs Jacobians; they differ at second order
    in the initial 1-degree errors, visible in the first updates)."""
    _, res = short
    for fm, fu in ((0, 2), (1, 3), (4, 5)):
        rel = np.abs(res.nees[fu] / res.nees[fm] - 1.0)
        assert rel.max() < 0.05 and rel[10:].max() < 0.01, (rel.max(), rel[10:].max())


def knowledge_report(res, f, tail=0.5):
    """3-sigma knowledge [deg] per body axis over the last `tail` of the run: filter-predicted
    (RMS of sigma) and actual (ensemble RMS error), and the largest predicted 3 sigma."""
    t0 = int((1.0 - tail) * res.t_s.size)
    pred = 3.0 * np.degrees(np.sqrt(np.mean(res.rms_sigma[f, t0:, :3] ** 2, axis=0)))
    act = 3.0 * np.degrees(np.sqrt(np.mean(res.rms_err[f, t0:, :3] ** 2, axis=0)))
    worst = 3.0 * np.degrees(res.rms_sigma[f, t0:, :3].max(axis=0))
    return pred, act, worst


@pytest.mark.slow
def test_acceptance_100_runs_one_orbit():
    """Acceptance: 100 runs x 5700 s at 1 Hz, gyro + star tracker and gyro + magnetometer + fine
    sun sensor (through eclipse), MEKF and USQUE (and gyro + magnetometer + horizon sensor, the
horizon in view a third of the orbit): >= 90 % of the steps inside the 95 % bounds
    of chi2(600)/100 (resp. chi2(300)/100 for the attitude block), time-mean NEES within 0.3
    of 6, 3-sigma containment in [0.98, 1] per axis, bias inside its 3 sigma at the end."""
    scn, res = run(100, 5700.0)
    lo, hi = chi2_bounds(6, 100)
    print(f"\nNEES 95% bounds for 100 runs: [{lo:.3f}, {hi:.3f}]")
    for f in range(len(SPECS)):
        frac, frac_att, inside = check_consistency(res, f, 0.90, 0.3)
        pred, act, worst = knowledge_report(res, f)
        fs = res.final_sigma[f][:, 3:].mean(axis=0)
        print(f"{NAMES[f]:>20}: NEES mean {res.nees[f].mean():.3f}, steps in bounds "
              f"{frac:.3f} (att {frac_att:.3f}); inside 3 sigma {np.round(inside, 4)}")
        print(f"{'':>20}  3-sigma knowledge, 2nd half orbit [deg] predicted "
              f"{np.round(pred, 3)} actual {np.round(act, 3)} worst predicted "
              f"{np.round(worst, 3)}; final bias sigma {np.round(fs * 180 / math.pi * 3600, 3)}"
              " deg/h")


def convergence(res, f):
    c = res.conv_t_s[f]
    return np.median(c), np.percentile(c, 90), c.max()


def check_large_error(res, t_final_max, min_usque_converged):
    """The MEKF converges in every run; USQUE (whose unscented update can lock onto a wrong
    attitude and gyro bias from a 90 deg error: ~1 % of runs, docs/estimation.md) in at least
    min_usque_converged of them. Converged runs end below 2 deg and inside 3 sigma; USQUE's
    median time to stay below 2 deg is under half the MEKF's."""
    for f in range(2):
        assert res.ok[f].all()
        final_deg = np.degrees(np.linalg.norm(res.final_err[f][:, :3], axis=1))
        conv = (res.conv_t_s[f] <= t_final_max) & (final_deg < 2.0)
        if f == 0:
            assert conv.all()
        else:
            assert conv.sum() >= min_usque_converged, conv.sum()
        inside = np.abs(res.final_err[f][conv]) <= 3.0 * res.final_sigma[f][conv]
        assert inside.mean() >= 0.98
    med_m, med_u = np.median(res.conv_t_s[0]), np.median(res.conv_t_s[1])
    assert med_u < 0.5 * med_m, (med_u, med_m)


def run_large(n_runs, duration_s):
    scn = M.acceptance_scenario(n_runs, duration_s, init_error_deg=90.0, p0_att_deg=60.0,
                                bias_std_rad_s=BIAS_STD)
    specs = [M.FilterSpec("mekf", M.USE_MAG | M.USE_SUN),
             M.FilterSpec("usque", M.USE_MAG | M.USE_SUN)]
    return M.run_monte_carlo(scn, specs, conv_deg=2.0)


def test_short_90_degree_initial_error():
    """90 deg initial error about a random axis, P0 = (60 deg)^2 per axis, gyro + mag + sun,
    10 runs x 1000 s: the MEKF converges in all, USQUE in at least 9, each staying below 2 deg
    from 900 s on at the latest (check_large_error)."""
    res = run_large(10, 1000.0)
    check_large_error(res, 900.0, 9)


@pytest.mark.slow
def test_acceptance_90_degree_initial_error():
    """As the short test with 100 runs x 2000 s; prints the convergence-time distributions."""
    res = run_large(100, 2000.0)
    check_large_error(res, 1000.0, 97)
    print()
    for f, name in enumerate(("MEKF", "USQUE")):
        med, p90, mx = convergence(res, f)
        frac = [np.mean(res.conv_t_s[f] < t) for t in (10, 60, 300, 600)]
        print(f"{name:>6} from 90 deg: time to stay below 2 deg median {med:.0f} s, 90 % "
              f"{p90:.0f} s, max {mx:.0f} s; converged by 10/60/300/600 s: "
              f"{np.round(frac, 2)}; mean error at 10/60/300 s "
              f"{np.round(np.degrees(res.ang_mean_rad[f, [9, 59, 299]]), 2)} deg")
