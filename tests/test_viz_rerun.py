"""cubesat_env.viz.rerun_log: recordings that rerun itself reads back with the right values.

Tolerances: scalars are stored as float64 (compared to 1e-9); rerun stores transforms, arrows
and positions as float32, so those are compared to float32 resolution (quaternion components
to 2e-7, directions to 1e-6 of their length, km positions to 1e-6 relative)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pytest

from cubesat_env.tasks import ENV_ID

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from agents.rollout import collect_episodes  # noqa: E402
from cubesat_env.rotations import from_xyzw, quat_to_dcm  # noqa: E402
from cubesat_env.viz import rerun_log  # noqa: E402
from cubesat_env.viz.rerun_log import quat_bi_to_rerun_xyzw, record  # noqa: E402

N_STEPS = 50


def _hamilton(p, q):
    """Hamilton product of scalar-last quaternions (rerun's / glam's convention)."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return np.array([pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw,
                     pw * qw - px * qx - py * qy - pz * qz])


def _rotate_xyzw(q, v):
    """Active rotation of v by the unit quaternion q (x, y, z, w): q (0, v) q*."""
    conj = np.array([-q[0], -q[1], -q[2], q[3]])
    return _hamilton(_hamilton(q, np.array([*v, 0.0])), conj)[:3]


def _read(path):
    """entity path -> {"static": {component: value}, "time_ns": (n,), component: (n, ...)}."""
    temporal = defaultdict(lambda: defaultdict(list))
    static: dict[str, dict] = defaultdict(dict)
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        cols = [n for n in batch.schema.names if n != "rerun.controls.RowId"]
        if chunk.is_static:
            for c in cols:
                static[chunk.entity_path][c] = batch.column(c).to_pylist()[-1]
            continue
        ent = temporal[chunk.entity_path]
        ent["time_ns"].append(batch.column(rerun_log.TIMELINE).cast("int64").to_numpy())
        for c in cols:
            if c != rerun_log.TIMELINE:
                ent[c].extend(batch.column(c).to_pylist())
    out = {}
    for path_, ent in temporal.items():
        t = np.concatenate(ent.pop("time_ns"))
        order = np.argsort(t, kind="stable")
        out[path_] = {"time_ns": t[order], **{c: np.array(v, dtype=np.float64)[order]
                                              for c, v in ent.items() if c.split(":")[1]
                                              not in ("labels", "colors")}}
    for path_, comps in static.items():
        out.setdefault(path_, {})["static"] = comps
    return out


@pytest.fixture(scope="module")
def rollouts():
    p = collect_episodes(ENV_ID["pointing"], "pd", [0], max_steps=N_STEPS)
    d = collect_episodes(ENV_ID["detumble"], "bdot", [0], max_steps=N_STEPS)
    return p + d


@pytest.fixture(scope="module")
def recording(rollouts, tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "episodes.rrd"
    assert record(rollouts, path=str(path)) == str(path)
    return path, _read(path)


def test_conversion_is_the_inverse_rotation():
    """The body +x axis drawn in the ECI scene is dcm_bi^T [1, 0, 0] (exact, float64)."""
    rng = np.random.default_rng(7)
    for q in rng.normal(size=(20, 4)):
        q_bi = q / np.linalg.norm(q)
        xyzw = quat_bi_to_rerun_xyzw(q_bi)
        dcm_ib = quat_to_dcm(q_bi).T
        for axis in np.eye(3):
            np.testing.assert_allclose(_rotate_xyzw(xyzw, axis), dcm_ib @ axis, atol=1e-12)
        np.testing.assert_allclose(from_xyzw(xyzw), q_bi, atol=1e-15)
    np.testing.assert_allclose(quat_bi_to_rerun_xyzw([2.0, 0, 0, 0]), [0, 0, 0, 1])
    with pytest.raises(ValueError, match="4 components"):
        quat_bi_to_rerun_xyzw([1.0, 0, 0])


def test_entities(recording):
    path, data = recording
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    p, d = "/episodes/pointing_seed0", "/episodes/detumble_seed0"
    expected = [
        "/scene/earth", f"{p}/scene/orbit", f"{p}/scene/spacecraft", f"{p}/scene/spacecraft/body",
        f"{p}/scene/spacecraft/axes", f"{p}/scene/target", f"{p}/scene/target/axes",
        f"{p}/scene/sun_dir", f"{p}/scene/mag_dir", f"{p}/rates/omega_bi_b_deg_s",
        f"{p}/rates/rate_deg_s", f"{p}/attitude/att_err_deg", f"{p}/estimator/est_att_err_deg",
        f"{p}/estimator/est_att_3sigma_deg", f"{p}/estimator/est_att_3sigma_rss_deg",
        f"{p}/wheels/wheel_rate_rad_s", f"{p}/action/action", f"{p}/reward/reward",
        f"{p}/reward/reward_terms/state", f"{p}/reward/reward_terms/effort", f"{p}/meta",
        f"{d}/scene/spacecraft", f"{d}/rates/rate_deg_s", f"{d}/dipole/dipole_b_am2",
        f"{d}/action/action", f"{d}/field/mag_b_ut",
    ]
    missing = [e for e in expected if e not in data]
    assert not missing, missing
    assert f"{d}/scene/target" not in data and f"{d}/attitude/att_err_deg" not in data
    assert data["/scene/earth"]["static"]["Ellipsoids3D:half_sizes"][0][0] == pytest.approx(
        6378.137, abs=1e-3)


def test_rerun_cli_verifies_the_file(recording):
    """`rerun rrd verify` (the CLI shipped with the SDK) loads and interprets the file."""
    exe = shutil.which("rerun", path=os.path.dirname(sys.executable))
    if exe is None:
        pytest.skip("no rerun CLI next to this Python")
    res = subprocess.run([exe, "rrd", "verify", str(recording[0])], capture_output=True,
                         text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "verified without error" in res.stdout + res.stderr


def test_time_series_values(recording, rollouts):
    _, data = recording
    for r in rollouts:
        prefix = f"/episodes/{r['meta']['task']}_seed0"
        t_ns = np.round(r["t_s"] * 1e9)
        rate = data[f"{prefix}/rates/rate_deg_s"]
        np.testing.assert_array_equal(rate["time_ns"], t_ns)  # sim_time is t_s
        np.testing.assert_allclose(rate["Scalars:scalars"][:, 0], r["rate_deg_s"], rtol=0,
                                   atol=1e-9)
        omega = data[f"{prefix}/rates/omega_bi_b_deg_s"]["Scalars:scalars"]
        np.testing.assert_allclose(omega, np.degrees(r["omega_bi_b"]), rtol=0, atol=1e-9)
        action = data[f"{prefix}/action/action"]  # no action at the reset row
        np.testing.assert_array_equal(action["time_ns"], t_ns[1:])
        np.testing.assert_allclose(action["Scalars:scalars"], r["action"][1:], atol=1e-9)
        term = data[f"{prefix}/reward/reward_terms/state"]["Scalars:scalars"][:, 0]
        np.testing.assert_allclose(term, r["reward_terms/state"], atol=1e-9)
    p = rollouts[0]
    est = data["/episodes/pointing_seed0/estimator/est_att_3sigma_rss_deg"]["Scalars:scalars"]
    np.testing.assert_allclose(est[:, 0], np.linalg.norm(p["est_att_3sigma_deg"], axis=1),
                               atol=1e-9)
    labels = data["/episodes/pointing_seed0/rates/omega_bi_b_deg_s"]["static"]
    assert labels["SeriesLines:names"] == ["x", "y", "z"]


def test_scene_values(recording, rollouts):
    _, data = recording
    p = rollouts[0]
    sc = data["/episodes/pointing_seed0/scene/spacecraft"]
    np.testing.assert_array_equal(sc["time_ns"], np.round(p["t_s"] * 1e9))
    q_xyzw = sc["Transform3D:quaternion"][:, 0, :]
    q_back = from_xyzw(q_xyzw)
    sign = np.sign(np.sum(q_back * p["q_bi"], axis=1, keepdims=True))
    np.testing.assert_allclose(sign * q_back, p["q_bi"], atol=2e-7)  # float32 storage
    np.testing.assert_allclose(sc["Transform3D:translation"][:, 0, :], p["r_i"] * 1e-3,
                               rtol=1e-6)
    # the drawn body +x arrow, rotated by the logged transform, is dcm_bi^T [1, 0, 0]
    axes = np.array(data["/episodes/pointing_seed0/scene/spacecraft/axes"]["static"][
        "Arrows3D:vectors"])
    length = rerun_log.AXIS_LENGTH_KM
    np.testing.assert_allclose(axes, np.eye(3) * length)
    for t in (0, 17, N_STEPS):
        drawn = _rotate_xyzw(q_xyzw[t], axes[0]) / length
        np.testing.assert_allclose(drawn, quat_to_dcm(p["q_bi"][t]).T[:, 0], atol=1e-6)
    target = data["/episodes/pointing_seed0/scene/target"]["Transform3D:quaternion"][:, 0, :]
    q_ri = from_xyzw(target)
    sign = np.sign(np.sum(q_ri * p["q_ri"], axis=1, keepdims=True))
    np.testing.assert_allclose(sign * q_ri, p["q_ri"], atol=2e-7)
    # Sun and field arrows start at the spacecraft and point along dcm_ib sun_hat_b, dcm_ib B_b
    dcm_ib = np.swapaxes(quat_to_dcm(p["q_bi"]), 1, 2)
    for name, key in (("sun_dir", "sun_hat_b"), ("mag_dir", "mag_b_t")):
        if key not in p:
            continue
        arrows = data[f"/episodes/pointing_seed0/scene/{name}"]
        v_i = np.einsum("tij,tj->ti", dcm_ib, p[key])
        v_i /= np.linalg.norm(v_i, axis=1, keepdims=True)
        np.testing.assert_allclose(arrows["Arrows3D:vectors"][:, 0, :] /
                                   rerun_log.VECTOR_LENGTH_KM, v_i, atol=1e-6)
        np.testing.assert_allclose(arrows["Arrows3D:origins"][:, 0, :], p["r_i"] * 1e-3,
                                   rtol=1e-6)
    orbit = np.array(data["/episodes/pointing_seed0/scene/orbit"]["static"][
        "LineStrips3D:strips"][0])
    np.testing.assert_allclose(orbit, p["r_i"] * 1e-3, rtol=1e-6)


def test_minimal_and_repeated_rollouts(tmp_path, rollouts):
    """Only t_s and one series: no scene, still a valid recording; same seed twice gets two
    distinct entity prefixes."""
    t = np.arange(5) * 2.0
    minimal = {"t_s": t, "rate_deg_s": np.linspace(3.0, 1.0, 5), "meta": {"task": "x", "seed": 1}}
    path = tmp_path / "m.rrd"
    record([minimal, minimal], path=str(path))
    data = _read(path)
    assert "/episodes/x_seed1/rates/rate_deg_s" in data
    assert "/episodes/x_seed1_1/rates/rate_deg_s" in data
    assert not any("/scene/" in k and k.startswith("/episodes") for k in data)
    np.testing.assert_array_equal(data["/episodes/x_seed1/rates/rate_deg_s"]["time_ns"],
                                  t * 1e9)
    named = tmp_path / "n.rrd"
    record(rollouts[0], path=str(named), names=["my run/1"])
    assert "/episodes/my_run_1/rates/rate_deg_s" in _read(named)


def test_bad_input(tmp_path, rollouts):
    good = str(tmp_path / "a.rrd")
    with pytest.raises(ValueError, match="no rollouts"):
        record([], path=good)
    with pytest.raises(ValueError, match="path"):
        record(rollouts, path=None)
    with pytest.raises(ValueError, match=".rrd"):
        record(rollouts, path=str(tmp_path / "a.txt"))
    with pytest.raises(ValueError, match="t_s"):
        record([{"rate_deg_s": np.zeros(3)}], path=good)
    with pytest.raises(ValueError, match="time points"):
        record([{"t_s": np.arange(3.0), "rate_deg_s": np.zeros(4)}], path=good)
    with pytest.raises(ValueError, match="distinct"):
        record(rollouts, path=good, names=["a", "a"])
    with pytest.raises(ValueError, match="names for"):
        record(rollouts, path=good, names=["a"])
