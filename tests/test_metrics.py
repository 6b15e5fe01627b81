"""agents.metrics on constructed trajectories with answers known by hand."""

import numpy as np
import pytest

from agents import metrics as M


def grid(n, dt=1.0):
    return np.arange(n + 1) * dt  # row 0 = reset, row i = end of period i


def test_settle_time_first_run_that_lasts_the_dwell():
    t = grid(20)
    x = np.full(21, 5.0)
    x[3:5] = 0.5   # periods 3-4 below: 2 s, shorter than the dwell of 3 s
    x[8:20] = 0.5  # periods 8.. below: lasts
    # the run starts at sample 8, which stands for the period (7, 8]: settle time 7 s
    assert M.settle_index(t, x, 1.0, 3.0) == 8
    assert M.settle_time_s(t, x, 1.0, 3.0) == 7.0
    # a run of exactly the dwell counts (the envs' timer: >= dwell - 1e-9)
    assert M.settle_time_s(t, x, 1.0, 2.0) == 2.0


def test_settle_time_never_and_reset_row_ignored():
    t = grid(10)
    x = np.full(11, 5.0)
    x[0] = 0.0  # the reset row stands for no period
    x[10] = 0.0
    assert M.settle_index(t, x, 1.0, 3.0) == -1
    assert np.isnan(M.settle_time_s(t, x, 1.0, 3.0))
    assert np.isnan(M.steady_state(t, x, 1.0, 3.0))
    assert np.isnan(M.overshoot(t, x, 1.0, 3.0))


def test_settle_time_matches_timer_with_half_second_period():
    # the envs count time below the threshold per period: 0.5 s periods, dwell 30 s
    t = grid(200, 0.5)
    x = np.linspace(2.0, 0.0, 201)  # crosses 0.1 deg at sample 191 (x = 0.1 exactly: not <)
    i = int(np.flatnonzero(x < 0.1)[0])
    timer, settle = 0.0, None
    for k in range(1, 201):
        timer = timer + 0.5 if x[k] < 0.1 else 0.0
        if timer >= 30.0 - 1e-9:
            settle = t[k] - 30.0
            break
    assert settle is None  # only 10 samples below: never held 30 s
    assert np.isnan(M.settle_time_s(t, x, 0.1, 30.0))
    x2 = np.concatenate([np.linspace(2.0, 0.05, 41), np.full(160, 0.05)])
    timer = 0.0
    for k in range(1, 201):
        timer = timer + 0.5 if x2[k] < 0.1 else 0.0
        if timer >= 30.0 - 1e-9:
            settle = t[k] - 30.0
            break
    assert M.settle_time_s(t, x2, 0.1, 30.0) == settle
    assert i > 0


def test_steady_state_is_the_settling_dwell_whatever_follows():
    # the same approach, then an episode that ends at success (mission) or runs on (pointing):
    # the steady-state error is identical
    t = grid(100)
    x = np.full(101, 10.0)
    x[20:30] = np.linspace(0.09, 0.01, 10)  # below from sample 20 on; dwell 10 s = 10 samples
    x[30:] = 50.0  # leaves afterwards (episode that runs on)
    ended = slice(0, 30)  # success ends the episode at sample 29
    ss_long = M.steady_state(t, x, 0.1, 10.0)
    ss_short = M.steady_state(t[ended], x[ended], 0.1, 10.0)
    assert ss_long == ss_short == pytest.approx(np.median(np.linspace(0.09, 0.01, 10)),
                                                rel=1e-15)
    # the old "last 20 % of the episode" would have read 50 and 10 instead


def test_final_value_last_dwell():
    t = grid(10)
    x = np.arange(11, dtype=float)
    assert M.final_value(t, x, 3.0) == 9.0  # samples 8, 9, 10 in (7, 10]
    assert M.final_value(t[:2], x[:2], 3.0) == 1.0  # reset row excluded


def test_overshoot_from_first_entry_to_end_of_dwell():
    t = grid(30)
    x = np.full(31, 5.0)
    x[5] = 0.5   # first entry at sample 5
    x[6] = 2.5   # goes back out: the overshoot
    x[7:20] = 0.2  # settles from sample 7 (time 6), dwell 4 s ends at t = 10
    x[20:] = 9.0  # later departure outside the window
    assert M.settle_time_s(t, x, 1.0, 4.0) == 6.0
    assert M.overshoot(t, x, 1.0, 4.0) == 2.5
    x[6] = 0.3  # never left: overshoot below the threshold, the settle starts at 5 s -> time 4
    assert M.settle_time_s(t, x, 1.0, 4.0) == 4.0
    assert M.overshoot(t, x, 1.0, 4.0) == 0.5


def test_energy():
    assert M.energy_j(np.array([1.0, 2.0, 3.0]), 0.5) == 3.0
    with pytest.raises(ValueError, match="control_period_s"):
        M.energy_j(np.ones(3), 0.0)
    with pytest.raises(ValueError, match="power_w"):
        M.energy_j(np.ones((2, 2)), 1.0)


def test_pareto_front_and_placement():
    tm = np.array([1.0, 2.0, 3.0, 2.5, 1.0, np.nan])
    en = np.array([10.0, 5.0, 1.0, 6.0, 12.0, 0.1])
    # (2.5, 6) is dominated by (2, 5); (1, 12) by (1, 10); NaN never on the front
    assert M.pareto_front(tm, en).tolist() == [0, 1, 2]
    ft, fe = tm[[0, 1, 2]], en[[0, 1, 2]]
    assert M.dominated_by(2.5, 6.0, ft, fe)
    assert not M.dominated_by(0.5, 100.0, ft, fe)  # faster than every point
    assert not M.dominated_by(2.0, 5.0, ft, fe)    # a point of the front itself
    assert M.front_value_at(7.5, fe, ft) == pytest.approx(1.5)  # time at energy 7.5
    assert np.isnan(M.front_value_at(20.0, fe, ft))


def test_shape_errors():
    with pytest.raises(ValueError, match="same length"):
        M.settle_index(np.zeros(3), np.zeros(4), 1.0, 1.0)


def test_front_of_keeps_unreliable_points_off_the_front():
    from agents.benchmark import front_of

    pts = [{"label": "fast, 40 %", "success_rate": 0.4, "time": 0.2, "energy": 1e4},
           {"label": "a", "success_rate": 1.0, "time": 0.3, "energy": 200.0},
           {"label": "b", "success_rate": 0.97, "time": 0.8, "energy": 80.0},
           {"label": "c", "success_rate": 1.0, "time": 0.4, "energy": 300.0}]
    rows = {"rl": {"success_rate": 1.0, "detumble_orbits_median": 0.35,
                   "mtq_energy_j_median": 600.0}}
    fr = front_of(pts, rows, "detumble")
    assert fr["front"].tolist() == [1, 2]
    rl = fr["agents"]["rl"]
    assert rl["dominated"]  # (0.3, 200) beats (0.35, 600)
    assert rl["front_energy_at_time"] == pytest.approx(200.0 + (80.0 - 200.0) * 0.05 / 0.5)
