"""The OpenMP wait policy that ``import cubesat_env`` sets, as the OpenMP runtime reads it.

libgomp prints the values it read at start with ``OMP_DISPLAY_ENV=VERBOSE``; each case runs in
a fresh interpreter (the policy is read once, when numba's OpenMP layer loads). Its display
shows an unset policy as 'PASSIVE' too, so the test reads the spin count it derived: 0 for
PASSIVE, 300000 when unset (spin ~0.3 s worth, then sleep), 3e10 for ACTIVE.
"""

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CODE = """
import cubesat_env, numba, numpy as np
@numba.njit(parallel=True)
def f(x):
    s = 0.0
    for i in numba.prange(x.size):
        s += x[i]
    return s
f(np.ones(1000))
print("layer", numba.threading_layer())
"""


def _run(policy):
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY",
                                                            "NUMBA_THREADING_LAYER")}
    env.update(OMP_DISPLAY_ENV="VERBOSE", PYTHONPATH=ROOT)
    if policy is not None:
        env["OMP_WAIT_POLICY"] = policy
    proc = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True,
                          text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    if "layer omp" not in proc.stdout:
        pytest.skip(f"numba picked another threading layer: {proc.stdout.strip()}")
    return proc.stderr


@pytest.mark.parametrize("user, policy, spin", [(None, "PASSIVE", "0"),
                                                ("ACTIVE", "ACTIVE", "30000000000")])
def test_import_sets_passive_wait_policy_unless_the_user_chose_one(user, policy, spin):
    err = _run(user)
    assert f"OMP_WAIT_POLICY = '{policy}'" in err, err
    assert f"GOMP_SPINCOUNT = '{spin}'" in err, err
