"""Seeded trajectories match the recorded fingerprints (tests/fingerprints.py).

On the CPU and numba build that recorded them the hashes are exact (``python -m
tests.fingerprints``); this test is the portable half: the same info keys, the same
observation layout and the sampled observations within a tolerance that follows from rounding.
One step does ~10 RK4 substeps of O(1)-conditioned arithmetic; libm results may differ by an
ulp between CPUs and such differences grow at most linearly with the number of operations on a
non-chaotic rigid body over these short runs, so 300 steps x 10 substeps x ~1e3 operations x
eps ~ 7e-10 relative; the bound below takes 1e-8 (and an absolute 1e-8 on O(1) features).
"""

import json

import numpy as np
import pytest

from tests.fingerprints import DATA, run

REF = json.loads(DATA.read_text())


@pytest.mark.parametrize("env_id", sorted(REF))
def test_trajectory_matches_fingerprint(env_id):
    ref, now = REF[env_id], run(env_id)
    assert now["single"]["info_keys"] == ref["single"]["info_keys"]
    a, b = np.array(now["single"]["obs_samples"]), np.array(ref["single"]["obs_samples"])
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.array(now["vector"]["last_obs"]),
                               np.array(ref["vector"]["last_obs"]), rtol=1e-8, atol=1e-8)
