"""Rerun recordings of whole rollouts (``agents.rollout.collect_episode`` dicts).

    from cubesat_env.viz.rerun_log import record
    record(rollouts, path="episodes.rrd")      # then: rerun episodes.rrd
    record(rollouts, spawn=True)               # live viewer

Everything is sent with ``send_columns`` on one ``sim_time`` timeline (a duration: the rollout's
``t_s`` in seconds). Entity tree (``<name>`` per rollout, see docs/rerun.md):

* ``/scene/earth``: the WGS-84 ellipsoid [km], static. The 3D scene is ECI in km.
* ``/episodes/<name>/scene/orbit``: the orbit track ``r_i`` [km] as a line strip, static.
* ``/episodes/<name>/scene/spacecraft``: Transform3D (translation ``r_i`` [km], rotation from
  ``q_bi``); its children ``body`` (box of the spacecraft's proportions, drawn
  ``BODY_LENGTH_KM`` long) and ``axes`` (body x, y, z arrows), static in body axes.
* ``/episodes/<name>/scene/target`` (pointing): Transform3D from ``q_ri`` with ``axes`` arrows.
* ``/episodes/<name>/scene/sun_dir``, ``mag_dir``: arrows from the spacecraft along the Sun
  direction (needs ``sun_hat_b`` or ``sun_hat_i`` in the rollout) and the geomagnetic field.
* ``/episodes/<name>/<group>/<series>``: time series (Scalars), units in the names, e.g.
  ``rates/omega_bi_b_deg_s``, ``attitude/att_err_deg``, ``estimator/est_att_3sigma_rss_deg``,
  ``reward/reward_terms/state``; every other numeric key lands in ``other/<key>``.

Quaternions: ``q_bi`` (scalar first) maps ECI components to body components,
``dcm_bi = quat_to_dcm(q_bi)``. Rerun wants the pose of the child (body) in the parent (ECI):
the active rotation ``dcm_ib = dcm_bi^T``, whose Hamilton quaternion is the same q_bi written
scalar last. :func:`quat_bi_to_rerun_xyzw` is the only place that conversion happens.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
import uuid
import warnings
from collections.abc import Sequence

import numpy as np

from ..constants import WGS84_A_M
from ..rotations import quat_to_dcm, to_xyzw

TIMELINE = "sim_time"
KM_PER_M = 1.0e-3
BODY_LENGTH_KM = 500.0  # drawn length of the spacecraft's longest edge (exaggerated)
AXIS_LENGTH_KM = 900.0  # body axes arrows
TARGET_AXIS_LENGTH_KM = 1300.0  # target axes arrows (longer, paler)
VECTOR_LENGTH_KM = 1800.0  # Sun and magnetic-field direction arrows
WGS84_B_M = WGS84_A_M * (1.0 - 1.0 / 298.257223563)

XYZ = ("x", "y", "z")
AXIS_COLORS = ((230, 60, 60), (60, 200, 60), (70, 110, 240))
TARGET_COLORS = ((250, 170, 170), (170, 240, 170), (170, 190, 250))
SUN_COLOR, MAG_COLOR = (255, 200, 40), (200, 80, 220)

#: Time-series groups: entity group -> panel title (one unit per panel).
GROUPS = {
    "rates": "body rate [deg/s]",
    "attitude": "true attitude error [deg]",
    "estimator": "attitude knowledge error and 3-sigma [deg]",
    "wheels": "wheel speed [rad/s]",
    "dipole": "commanded dipole [A m^2]",
    "action": "action [-1, 1 of the limit]",
    "reward": "reward and its terms [-]",
    "gyro_bias": "gyro bias estimate [deg/h]",
    "rate_estimate": "rate knowledge error [deg/s]",
    "field": "geomagnetic field, body axes [uT]",
    "power": "actuator power [W]",
    "environment": "Sun: visible fraction, direction in body axes [-]",
    "flags": "flags [0/1]",
    "observation": "observation [-]",
    "other": "other info keys (units in the names)",
}
MAIN_GROUPS = ("rates", "attitude", "estimator", "wheels", "dipole", "action", "reward")

#: rollout key -> (group, series name with its unit, scale factor, component labels)
SERIES = {
    "omega_bi_b": ("rates", "omega_bi_b_deg_s", np.degrees(1.0), XYZ),
    "rate_deg_s": ("rates", "rate_deg_s", 1.0, None),
    "att_err_deg": ("attitude", "att_err_deg", 1.0, None),
    "est_att_err_deg": ("estimator", "est_att_err_deg", 1.0, None),
    "est_att_3sigma_deg": ("estimator", "est_att_3sigma_deg", 1.0, ("3s_x", "3s_y", "3s_z")),
    "est_rate_err_deg_s": ("rate_estimate", "est_rate_err_deg_s", 1.0, None),
    "est_bias_rad_s": ("gyro_bias", "est_bias_deg_h", np.degrees(1.0) * 3600.0, XYZ),
    "wheel_rate_rad_s": ("wheels", "wheel_rate_rad_s", 1.0, "wheel"),
    "dipole_b_am2": ("dipole", "dipole_b_am2", 1.0, XYZ),
    "action": ("action", "action", 1.0, "a"),
    "reward": ("reward", "reward", 1.0, None),
    "mag_b_t": ("field", "mag_b_ut", 1.0e6, XYZ),
    "power_w": ("power", "power_w", 1.0, None),
    "sun_fraction": ("environment", "sun_fraction", 1.0, None),
    "sun_hat_b": ("environment", "sun_hat_b", 1.0, XYZ),
    "obs": ("observation", "obs", 1.0, "obs"),
}
#: keys drawn only in the 3D scene (not plotted)
SCENE_KEYS = ("t_s", "q_bi", "q_ri", "r_i", "sun_hat_i")


def _rerun():
    try:
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError("rerun recordings need the viz extra: pip install 'cubesat-env[viz]'"
                          ) from e
    return rr, rrb


def _viewer_executable() -> str | None:
    """The `rerun` viewer: on PATH, else next to this Python (a venv not activated)."""
    found = shutil.which("rerun") or shutil.which("rerun", path=os.path.dirname(sys.executable))
    return found


def quat_bi_to_rerun_xyzw(q_bi: np.ndarray) -> np.ndarray:
    """Rerun rotation (x, y, z, w) of a frame whose attitude relative to ECI is q_bi.

    q_bi (..., 4) scalar first, maps ECI components to body components (dcm_bi). Rerun's
    Transform3D places the child (body) in the parent (ECI) with the active rotation
    dcm_ib = dcm_bi^T; the Hamilton quaternion of that active rotation is q_bi itself, so the
    conversion is a reorder to scalar last (normalised). Also used for q_ri (target frame).
    """
    q = np.asarray(q_bi, dtype=np.float64)
    if q.shape[-1] != 4:
        raise ValueError(f"quaternions must have 4 components (scalar first), got {q.shape}")
    return to_xyzw(q / np.linalg.norm(q, axis=-1, keepdims=True))


def _entity_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-]", "_", str(name)) or "episode"


def _episode_names(rollouts: Sequence[dict], names: Sequence[str] | None) -> list[str]:
    if names is not None:
        if len(names) != len(rollouts):
            raise ValueError(f"{len(names)} names for {len(rollouts)} rollouts")
        out = [_entity_name(n) for n in names]
        if len(set(out)) != len(out):
            raise ValueError(f"episode names must be distinct as entity paths, got {out}")
        return out
    out: list[str] = []
    for i, r in enumerate(rollouts):
        meta = r.get("meta", {})
        base = _entity_name(f"{meta.get('task', 'episode')}_seed{meta.get('seed', i)}")
        name, k = base, 1
        while name in out:
            name, k = f"{base}_{k}", k + 1
        out.append(name)
    return out


def _check(rollout: dict, index: int) -> int:
    """Number of time points; ValueError if t_s is missing or the arrays disagree with it."""
    if not isinstance(rollout, dict) or "t_s" not in rollout:
        raise ValueError(f"rollout {index}: expected a dict with a 't_s' array "
                         "(agents.rollout.collect_episode)")
    t = np.asarray(rollout["t_s"], dtype=np.float64)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)):
        raise ValueError(f"rollout {index}: t_s must be a non-empty 1-D finite array, got "
                         f"shape {t.shape}")
    for key, value in rollout.items():
        if key != "meta" and isinstance(value, np.ndarray) and value.shape[:1] != t.shape:
            raise ValueError(f"rollout {index}: {key!r} has {value.shape[:1]} time points, t_s "
                             f"has {t.size}")
    return t.size


def _time_column(rr, t_s: np.ndarray):
    return rr.TimeColumn(TIMELINE, duration=np.round(t_s * 1e9).astype("timedelta64[ns]"))


def _labels(spec, width: int) -> list[str] | None:
    if spec is None:
        return None
    if isinstance(spec, str):
        return [f"{spec}{k}" for k in range(width)]
    return list(spec)[:width] if len(spec) >= width else [f"c{k}" for k in range(width)]


def _series(rollout: dict) -> list[tuple[str, str, np.ndarray, list[str] | None]]:
    """(group, series path, values (T,) or (T, k) float64, labels) of every plotted key."""
    out = []
    for key, value in rollout.items():
        if key == "meta" or key in SCENE_KEYS or not isinstance(value, np.ndarray):
            continue
        if value.dtype.kind not in "biuf" or value.ndim > 2 or value.size == 0:
            continue  # text, images, or nothing to plot (no wheels on a detumble craft)
        v = value.astype(np.float64)
        if key in SERIES:
            group, name, scale, labels = SERIES[key]
            v = v * scale
        elif value.dtype == np.bool_:
            group, name, labels = "flags", key, "c"
        elif key.startswith("reward_terms/"):
            group, name, labels = "reward", key, None
        else:
            group, name, labels = "other", key, "c"
        width = v.shape[1] if v.ndim == 2 else 1
        out.append((group, name, v, _labels(labels, width) if v.ndim == 2 else None))
        if key == "est_att_3sigma_deg" and v.ndim == 2:
            out.append(("estimator", "est_att_3sigma_rss_deg", np.linalg.norm(v, axis=1), None))
    return out


def _send_series(rec, rr, prefix: str, t_s: np.ndarray, rollout: dict) -> set[str]:
    groups = set()
    for group, name, v, labels in _series(rollout):
        keep = ~np.all(np.isnan(v.reshape(len(v), -1)), axis=1)  # e.g. the action at t = 0
        if not keep.any():
            continue
        path = f"{prefix}/{group}/{name}"
        rec.send_columns(path, indexes=[_time_column(rr, t_s[keep])],
                         columns=rr.Scalars.columns(scalars=v[keep]))
        names = labels if labels is not None else [name]
        rec.log(path, rr.SeriesLines(names=names), static=True)
        groups.add(group)
    return groups


def _box_half_sizes_km(meta: dict) -> np.ndarray:
    size = np.asarray(meta.get("spacecraft_size_m", (1.0, 1.0, 1.0)), dtype=np.float64)
    if size.shape != (3,) or np.any(size <= 0):
        size = np.ones(3)
    return 0.5 * BODY_LENGTH_KM * size / size.max()


def _axes_arrows(rr, length_km: float, colors, suffix: str):
    return rr.Arrows3D(vectors=np.eye(3) * length_km, colors=colors,
                       labels=[f"{a}_{suffix}" for a in XYZ])


def _send_scene(rec, rr, prefix: str, t_s: np.ndarray, rollout: dict) -> None:
    if "r_i" not in rollout:
        return
    r_km = np.asarray(rollout["r_i"], dtype=np.float64) * KM_PER_M
    scene = f"{prefix}/scene"
    time = _time_column(rr, t_s)
    rec.log(f"{scene}/orbit", rr.LineStrips3D([r_km], radii=15.0, colors=[(200, 200, 200)]),
            static=True)
    q_bi = rollout.get("q_bi")
    if q_bi is not None:
        rec.send_columns(f"{scene}/spacecraft", indexes=[time], columns=rr.Transform3D.columns(
            translation=r_km, quaternion=quat_bi_to_rerun_xyzw(q_bi)))
        rec.log(f"{scene}/spacecraft/body",
                rr.Boxes3D(half_sizes=[_box_half_sizes_km(rollout.get("meta", {}))],
                           colors=[(190, 190, 200)], fill_mode="solid"), static=True)
        rec.log(f"{scene}/spacecraft/axes", _axes_arrows(rr, AXIS_LENGTH_KM, AXIS_COLORS, "b"),
                static=True)
    q_ri = rollout.get("q_ri")
    if q_ri is not None:
        rec.send_columns(f"{scene}/target", indexes=[time], columns=rr.Transform3D.columns(
            translation=r_km, quaternion=quat_bi_to_rerun_xyzw(q_ri)))
        rec.log(f"{scene}/target/axes",
                _axes_arrows(rr, TARGET_AXIS_LENGTH_KM, TARGET_COLORS, "ref"), static=True)
    dcm_ib = np.swapaxes(quat_to_dcm(q_bi), -1, -2) if q_bi is not None else None
    directions = []
    if "sun_hat_i" in rollout:
        directions.append(("sun_dir", np.asarray(rollout["sun_hat_i"], float), SUN_COLOR, "Sun"))
    elif "sun_hat_b" in rollout and dcm_ib is not None:
        sun_i = np.einsum("tij,tj->ti", dcm_ib, np.asarray(rollout["sun_hat_b"], float))
        directions.append(("sun_dir", sun_i, SUN_COLOR, "Sun"))
    if "mag_b_t" in rollout and dcm_ib is not None:
        mag_i = np.einsum("tij,tj->ti", dcm_ib, np.asarray(rollout["mag_b_t"], float))
        directions.append(("mag_dir", mag_i, MAG_COLOR, "B"))
    for name, vec_i, color, label in directions:
        norm = np.linalg.norm(vec_i, axis=1, keepdims=True)
        unit = np.divide(vec_i, norm, out=np.zeros_like(vec_i), where=norm > 0)
        n = len(t_s)
        rec.send_columns(f"{scene}/{name}", indexes=[time], columns=rr.Arrows3D.columns(
            origins=r_km, vectors=unit * VECTOR_LENGTH_KM, colors=np.tile(color, (n, 1)),
            labels=[label] * n))


def default_blueprint(names: Sequence[str], groups: set[str]):
    """The 3D ECI scene on the left; the time-series panels of the given groups on the right
    (main groups in a grid, the rest in tabs below), each panel showing every episode."""
    _, rrb = _rerun()
    scene = rrb.Spatial3DView(name="ECI scene [km] (spacecraft not to scale)", origin="/",
                              contents=["/scene/**", *[f"/episodes/{n}/scene/**" for n in names]])

    def panel(group: str):
        return rrb.TimeSeriesView(name=GROUPS[group], origin="/episodes",
                                  contents=[f"/episodes/{n}/{group}/**" for n in names])

    main = [panel(g) for g in MAIN_GROUPS if g in groups]
    rest = [panel(g) for g in GROUPS if g in groups and g not in MAIN_GROUPS]
    right = [rrb.Grid(*main, grid_columns=2, name="main")] if main else []
    if rest:
        right.append(rrb.Tabs(*rest, name="more"))
    plots = rrb.Vertical(*right, row_shares=[3, 1][:len(right)]) if right else None
    layout = rrb.Horizontal(scene, plots, column_shares=[2, 3]) if plots else scene
    return rrb.Blueprint(layout, rrb.TimePanel(timeline=TIMELINE), collapse_panels=False)


def record(rollouts: dict | Sequence[dict], path: str | None = None, spawn: bool = False,
           names: Sequence[str] | None = None, application_id: str = "cubesat_env"
           ) -> str | None:
    """Send whole rollouts to a rerun recording: a file at ``path`` (.rrd), a spawned viewer,
    or both. Returns the path written, or None when only spawning.

    rollouts: one rollout dict or a list (``agents.rollout.collect_episode``); names: entity
    names of the episodes (default ``<task>_seed<seed>``), each under ``/episodes/<name>``.
    """
    rr, _ = _rerun()
    if isinstance(rollouts, dict):
        rollouts = [rollouts]
    rollouts = list(rollouts)
    if not rollouts:
        raise ValueError("record: no rollouts given")
    if path is None and not spawn:
        raise ValueError("record: give a path (.rrd) and/or spawn=True")
    if path is not None and not str(path).endswith(".rrd"):
        raise ValueError(f"record: the path should end in .rrd, got {path!r}")
    for i, r in enumerate(rollouts):
        _check(r, i)
    episode_names = _episode_names(rollouts, names)
    groups = {g for r in rollouts for g, *_ in _series(r)}
    blueprint = default_blueprint(episode_names, groups)

    rec = rr.RecordingStream(application_id, recording_id=str(uuid.uuid4()))
    if spawn:
        rr.spawn(connect=path is None, default_blueprint=blueprint, recording=rec,
                 executable_path=_viewer_executable())
        if path is not None:  # the viewer and the file
            rec.set_sinks(rr.GrpcSink(), rr.FileSink(str(path)), default_blueprint=blueprint)
    else:
        rec.save(str(path), default_blueprint=blueprint)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    km = KM_PER_M
    rec.log("/scene/earth", rr.Ellipsoids3D(
        half_sizes=[[WGS84_A_M * km, WGS84_A_M * km, WGS84_B_M * km]],
        colors=[(60, 110, 190, 255)], fill_mode="transparentfillmajorwireframe"), static=True)
    for name, r in zip(episode_names, rollouts):
        t_s = np.asarray(r["t_s"], dtype=np.float64)
        prefix = f"/episodes/{name}"
        _send_scene(rec, rr, prefix, t_s, r)
        _send_series(rec, rr, prefix, t_s, r)
        meta = r.get("meta", {})
        text = "\n".join(f"{k}: {v}" for k, v in meta.items())
        rec.log(f"{prefix}/meta", rr.TextDocument(text), static=True)
    try:
        rec.flush()
    except RuntimeError as e:  # the spawned viewer is unreachable (e.g. no display)
        if path is None:
            raise
        warnings.warn(f"rerun viewer not reachable ({e}); the file {path} is written",
                      RuntimeWarning, stacklevel=2)
    rec.disconnect()
    return str(path) if path is not None else None

