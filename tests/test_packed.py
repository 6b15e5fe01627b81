"""cubesat_env._packed: an argument tree packed into one int64 table and rebuilt in a kernel."""

from typing import NamedTuple

import numpy as np
import pytest
from numba import literally, njit
from numba.core.errors import TypingError

from cubesat_env._packed import pack, unpack
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve


class Leaves(NamedTuple):
    f1: np.ndarray
    f3: np.ndarray
    flags: np.ndarray
    words: np.ndarray
    f32: np.ndarray
    frozen: np.ndarray
    strided: np.ndarray
    count: int
    scale: float
    on: bool


def _tree():
    rng = np.random.default_rng(0)
    frozen = rng.normal(size=5)
    frozen.flags.writeable = False
    base = rng.normal(size=(4, 6))
    return (rng.normal(size=(3, 2)),
            Leaves(rng.normal(size=7), rng.normal(size=(2, 3, 4)), rng.random(5) > 0.5,
                   rng.integers(0, 2**63, 4, dtype=np.uint64), rng.normal(size=(2, 2)).astype(
                       np.float32), frozen, base[:, ::2].T, -12, 0.1 + 0.2, True))


@njit
def _echo(table, layout):
    """Rebuild the tree, write through two of its arrays, return a digest of every leaf."""
    a, lv = unpack(table, literally(layout))
    a[1, 1] = -1.0
    lv.f3[1, 2, 3] = 9.0
    s = 0.0
    for x in lv.f1:
        s += x
    n_true = 0
    for x in lv.flags:
        n_true += 1 if x else 0
    return (a.sum(), s, lv.f3.sum(), n_true, lv.words[3], lv.f32[1, 0], lv.frozen.sum(),
            lv.strided.sum(), lv.strided[2, 1], lv.strided.shape[0], lv.count, lv.scale, lv.on)


def test_the_rebuilt_tree_is_the_packed_one():
    """Every leaf comes back with its values (ints exact, floats bit for bit, including a
    read-only and a strided, transposed view), and writes land in the caller's arrays."""
    tree = _tree()
    a, lv = tree
    table, layout = pack(tree)
    got = _echo(table, layout)
    assert a[1, 1] == -1.0 and lv.f3[1, 2, 3] == 9.0  # the kernel wrote into our arrays
    want = (a.sum(), lv.f1.sum(), lv.f3.sum(), int(lv.flags.sum()), int(lv.words[3]),
            float(lv.f32[1, 0]), lv.frozen.sum(), lv.strided.sum(), lv.strided[2, 1],
            lv.strided.shape[0], -12, 0.1 + 0.2, True)
    for g, w in zip(got, want, strict=True):
        assert g == pytest.approx(w, rel=1e-15, abs=0.0) if isinstance(w, float) else g == w
    assert got[11] == 0.1 + 0.2  # the float's bits, not a rounded value


def test_layout_keys_follow_the_types():
    t1, k1 = pack(_tree())
    t2, k2 = pack(_tree())
    assert k1 == k2 and t1.dtype == np.int64
    _, k3 = pack((np.zeros(3), np.zeros(3, dtype=np.int32)))
    assert k3 != k1


def test_unknown_layouts_and_leaves_are_refused():
    table, _ = pack((np.zeros(2),))
    with pytest.raises(TypingError, match="not registered"):
        _echo(table, "layout_0000000000000000")
    with pytest.raises(TypeError, match="cannot pack a str"):
        pack((np.zeros(2), "text"))


@pytest.mark.parametrize("task", ["detumble", "pointing", "mission"])
def test_one_compilation_serves_every_lane_count(task):
    """The step arguments of 1, 2 and 70 lanes have the same numba types, so a single env and
    any vector env share one compiled kernel (a read-only view at N = 1 once made the single
    env compile every task kernel again)."""
    spec = resolve(task)
    keys = {pack(BatchCore(spec, n)._record)[1] for n in (1, 2, 70)}
    assert len(keys) == 1
