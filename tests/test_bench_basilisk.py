"""bench/bench_basilisk.py: agreement with Basilisk on a short arc (skipped without bsk), and
the pieces that need no Basilisk (MRP conversions, the clean skip)."""

from __future__ import annotations

import importlib.util
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "bench"))
import bench_basilisk as bb  # noqa: E402

HAS_BSK = importlib.util.find_spec("Basilisk") is not None
needs_bsk = pytest.mark.skipif(not HAS_BSK, reason="Basilisk (pip install bsk) not installed")


def test_mrp_quaternion_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        s = bb.quat_to_mrp(q)
        assert np.linalg.norm(s) <= 1.0 + 1e-15  # the short set
        q2 = bb.mrp_to_quat(s)
        assert min(np.abs(q2 - q).max(), np.abs(q2 + q).max()) < 1e-14


def test_differences_measures_a_known_rotation():
    traj = np.zeros((2, 13))
    traj[:, 0] = 1.0
    traj[:, 7:10] = 100.0
    other = traj.copy()
    ang = 1e-3
    other[1, :4] = [np.cos(ang / 2), np.sin(ang / 2), 0.0, 0.0]
    other[1, 7] = 100.1
    d = bb.differences(traj, other)
    assert d["att_rad"] == pytest.approx(ang, rel=1e-9)
    assert d["wheel_rel"] == pytest.approx(0.1 / 100.1, rel=1e-9)
    with pytest.raises(ValueError, match="shapes differ"):
        bb.differences(traj, other[:1])


@pytest.mark.skipif(HAS_BSK, reason="checks the message printed when Basilisk is absent")
def test_skips_cleanly_without_basilisk(capsys):
    assert bb.main([]) == 0
    assert "skipped" in capsys.readouterr().out


@needs_bsk
def test_attitude_convention_matches_basilisk():
    assert bb.check_attitude_convention() < 1e-14


@needs_bsk
@pytest.mark.parametrize("amp_nm", [0.0, bb.TORQUE_AMP_NM])
def test_agrees_with_basilisk_over_60_s(amp_nm):
    # 60 s at 0.1 s: the same RK4 on the same equations; the only difference is MRP vs
    # quaternion truncation (~1e-12 rad per second here) and roundoff.
    sc = bb.Scenario(60.0 / bb.Scenario().period_s, amp_nm)
    hold = None if amp_nm == 0.0 else bb.DT_S
    d = bb.differences(bb.ours_run(sc, hold), bb.bsk_batch(sc, commander=amp_nm > 0)[0])
    assert d["att_rad"] < 1e-8
    assert d["rate_rad_s"] < 1e-12
    assert d["wheel_rel"] < 1e-12
    assert d["pos_m"] < 1e-6


@needs_bsk
def test_wrong_hub_inertia_convention_is_detected():
    # I_hub = J - sum Js g g^T counts the wheels' spin inertia once too little: visible in 60 s
    sc = bb.Scenario(60.0 / bb.Scenario().period_s)
    hub = sc.inertia_b - np.einsum("k,ki,kj->ij", sc.js, sc.axes_b, sc.axes_b)
    d = bb.differences(bb.ours_run(sc, None), bb.bsk_batch(sc, False, hub)[0])
    assert d["att_rad"] > 1e-5


@needs_bsk
def test_gravity_gradient_and_pyramid_agree_with_basilisk_over_60_s():
    # case (d): Basilisk's GravityGradientEffector, four pyramid wheels, commanded torques,
    # the non-diagonal 3U inertia. Each RK4 stage evaluates the gravity gradient at its own
    # attitude on both sides; with the torque held over the step (the code before) the rate
    # differs by ~1e-7 rad/s within the minute.
    sc = bb.Scenario(60.0 / bb.Scenario().period_s, bb.TORQUE_AMP_NM, pyramid=True,
                     gravity_gradient=True)
    assert sc.n_wheels == 4
    d = bb.differences(bb.ours_run(sc, bb.DT_S), bb.bsk_batch(sc, commander=True)[0])
    assert d["att_rad"] < 1e-8
    assert d["rate_rad_s"] < 1e-12
    assert d["wheel_rel"] < 1e-12
    assert d["pos_m"] < 1e-6
