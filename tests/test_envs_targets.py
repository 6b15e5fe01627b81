"""The envs' pointing targets are control.targets' (one definition, one set of kind codes),
checked against the geometry they must have, computed here independently."""

from __future__ import annotations

import numpy as np

from cubesat_env.control import targets as C
from cubesat_env.envs import kernels as K
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import TARGET_KINDS, resolve
from cubesat_env.rotations import quat_to_dcm

EPS = np.finfo(float).eps


def _unit(v):
    return v / np.linalg.norm(v)


def test_kind_codes_are_defined_once():
    assert TARGET_KINDS == tuple(C.TARGETS)
    assert [C.TARGETS[k] for k in TARGET_KINDS] == list(range(len(TARGET_KINDS)))


def test_env_sun_and_nadir_targets_have_the_targets_geometry():
    """Sun: body +z (SUN_AXIS_B) on the spacecraft->Sun line and body +x (SUN_SECONDARY_B)
    on the orbit normal's component normal to it (before: towards ECI z x sun, 35-144 deg
    from it over 40 seeded resets, median 70); rate zero. Nadir: LVLH (z to nadir, y to -h),
    rate h / |r|^2 in ECI axes. Unit vectors from a quaternion round trip: within 64 eps."""
    n = 6
    core = BatchCore(resolve("pointing"), n)
    opts = [{"target": "sun"}] * 3 + [{"target": "nadir"}] * 3
    core.reset_lanes(np.arange(n), list(range(100, 100 + n)), opts)
    tol = 64 * EPS
    for k in range(n):
        st = core.state
        r, v = st.r_i[k], st.v_i[k]
        h = np.cross(r, v)
        dcm_ri = quat_to_dcm(core.task[k, K.T_Q_REF:K.T_Q_REF + 4])  # rows: body axes in ECI
        w_ref = core.task[k, K.T_W_REF:K.T_W_REF + 3]
        assert core.task[k, K.T_KIND] == C.TARGETS[opts[k]["target"]]
        if opts[k]["target"] == "sun":
            s = _unit(st.sun_i[k] - r)
            x = _unit(h - (h @ s) * s)
            np.testing.assert_allclose(C.SUN_AXIS_B @ dcm_ri, s, atol=tol, rtol=0)
            np.testing.assert_allclose(C.SUN_SECONDARY_B @ dcm_ri, x, atol=tol, rtol=0)
            assert not w_ref.any()
        else:
            np.testing.assert_allclose(dcm_ri[2], -_unit(r), atol=tol, rtol=0)
            np.testing.assert_allclose(dcm_ri[1], -_unit(h), atol=tol, rtol=0)
            np.testing.assert_allclose(w_ref, h / (r @ r), rtol=16 * EPS, atol=0)
