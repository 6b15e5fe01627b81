"""Benchmark plots (matplotlib, Agg backend). Pure functions: they take per-episode metric
arrays or time histories and a path, write one PNG and return the path."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _ecdf(ax, values: np.ndarray, n_total: int, label: str) -> None:
    """Fraction of all n_total episodes with a value <= x (undefined values never count, so the
    curve ends at the success rate)."""
    v = np.sort(np.asarray(values, dtype=float)[np.isfinite(values)])
    if v.size == 0:
        ax.plot([], [], label=f"{label} (none)")
        return
    y = np.arange(1, v.size + 1) / n_total
    ax.step(np.concatenate([[0.0], v]), np.concatenate([[0.0], y]), where="post", label=label)


def _box(ax, data: Mapping[str, np.ndarray], ylabel: str, log: bool = False) -> None:
    names = list(data)
    vals = [np.asarray(data[n], float)[np.isfinite(data[n])] for n in names]
    keep = [i for i, v in enumerate(vals) if v.size]
    if keep:
        ax.boxplot([vals[i] for i in keep], whis=(5, 95), showfliers=True)
        ax.set_xticks(range(1, len(keep) + 1), [names[i] for i in keep])
    if log and keep and all(np.all(vals[i] > 0) for i in keep):
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def plot_distributions(results: Mapping[str, Mapping[str, Any]], task: str,
                       path: str | Path) -> Path:
    """Distributions across episodes, one curve / box per agent.

    results: agent -> per-episode arrays (agents.benchmark.run_episodes keys; each (K,)).
    detumble: ECDF of the detumble time [orbits] and box plots of the magnetorquer energy [J];
    pointing: ECDF of the settle time [s], box plots of the steady-state error [deg] (log)
    and of the peak wheel momentum [N m s]. Boxes: quartiles, whiskers 5th-95th percentile.
    """
    plt = _plt()
    path = Path(path)
    if task == "detumble":
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        for name, r in results.items():
            _ecdf(axes[0], r["detumble_orbits"], len(r["detumble_orbits"]), name)
        axes[0].set_xlabel("time to detumble [orbits]")
        axes[0].set_ylabel("fraction of episodes detumbled")
        axes[0].set_ylim(0, 1.02)
        axes[0].grid(True, alpha=0.3)
        axes[0].legend(loc="lower right")
        _box(axes[1], {n: r["mtq_energy_j"] for n, r in results.items()},
             "magnetorquer energy per episode [J]")
    elif task == "pointing":
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        for name, r in results.items():
            _ecdf(axes[0], r["settle_s"], len(r["settle_s"]), name)
        axes[0].set_xlabel("settle time [s]")
        axes[0].set_ylabel("fraction of episodes settled")
        axes[0].set_ylim(0, 1.02)
        axes[0].grid(True, alpha=0.3)
        axes[0].legend(loc="lower right")
        _box(axes[1], {n: r["steady_state_err_deg"] for n, r in results.items()},
             "steady-state error [deg]", log=True)
        _box(axes[2], {n: r["peak_wheel_momentum_nms"] for n, r in results.items()},
             "peak wheel momentum [N m s]")
    else:
        raise ValueError(f"task must be 'detumble' or 'pointing', got {task!r}")
    fig.suptitle(f"{task}: {len(next(iter(results.values()))['success'])} seeded episodes")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_time_histories(histories: Mapping[str, Sequence[Mapping[str, Any]]], task: str,
                        path: str | Path, threshold: float | None = None,
                        orbit_period_s: float | None = None) -> Path:
    """Example time histories, all agents overlaid, one panel per seed (3 per row).

    histories: agent -> episodes, each a mapping with "t_s" (T,) [s] and "rate_deg_s" (T,)
    (detumble) or "att_err_deg" (T,) (pointing), optionally "seed". threshold: the success
    threshold (deg/s or deg), drawn dashed; orbit_period_s: detumble time axis in orbits.
    detumble: true rate norm [deg/s] vs time; pointing: true attitude error [deg], log scale.
    """
    if task not in ("detumble", "pointing"):
        raise ValueError(f"task must be 'detumble' or 'pointing', got {task!r}")
    plt = _plt()
    path = Path(path)
    n = max((len(h) for h in histories.values()), default=0)
    if n == 0:
        raise ValueError("no histories to plot")
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.5 * ncols, 4.2 * nrows), squeeze=False)
    for j in range(n, nrows * ncols):
        axes.flat[j].set_visible(False)
    key = "rate_deg_s" if task == "detumble" else "att_err_deg"
    scale = orbit_period_s if (task == "detumble" and orbit_period_s) else 1.0
    for i in range(n):
        ax = axes.flat[i]
        seed = None
        for name, eps in histories.items():
            if i >= len(eps):
                continue
            h = eps[i]
            seed = h.get("seed", seed)
            y = np.asarray(h[key], float)
            ax.plot(np.asarray(h["t_s"], float) / scale, np.maximum(y, 1e-6), label=name, lw=1.2)
        if threshold is not None:
            ax.axhline(threshold, color="k", ls="--", lw=0.8, label="success threshold")
        ax.set_yscale("log")
        ax.set_xlabel("time [orbits]" if scale != 1.0 else "time [s]")
        ax.set_ylabel("true rate |omega| [deg/s]" if task == "detumble"
                      else "true attitude error [deg]")
        ax.set_title(f"seed {seed}" if seed is not None else f"episode {i}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_front(front: Mapping[str, Any], path: str | Path, title: str | None = None) -> Path:
    """Time-versus-energy plot of a classical family and the benchmarked agents.

    front: agents.benchmark.pareto's result ("points": family points with "label", "time",
    "energy"; "front": indices of the non-dominated ones; "agents": name -> "time",
    "energy"; "time_key", "energy_key", "unit"). Family points grey (success rate shown
    below 100 %), the Pareto front a line through its points, agents as labelled stars.
    Energy on a log axis."""
    plt = _plt()
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    pts = front["points"]
    tm = np.array([p["time"] for p in pts], float)
    en = np.array([p["energy"] for p in pts], float)
    ax.scatter(tm, en, color="0.6", s=22, label="family points", zorder=2)
    idx = np.asarray(front["front"], int)
    if idx.size:
        ax.plot(tm[idx], en[idx], "-o", color="C0", ms=5, lw=1.5, label="Pareto front",
                zorder=3)
    for p, t, e in zip(pts, tm, en):
        if np.isfinite(t) and np.isfinite(e):
            sr = p.get("success_rate", 1.0)
            ax.annotate(p["label"] + (f" ({sr:.0%} success)" if sr < 1 else ""), (t, e),
                        fontsize=7, color="0.35", xytext=(3, 3), textcoords="offset points")
    for i, (name, a) in enumerate(front["agents"].items()):
        if np.isfinite(a["time"]) and np.isfinite(a["energy"]):
            ax.scatter([a["time"]], [a["energy"]], marker="*", s=160, color=f"C{i + 1}",
                       edgecolor="k", lw=0.5, label=name, zorder=4)
    if np.all(en[np.isfinite(en)] > 0):
        ax.set_yscale("log")
    ax.set_xlabel(f"median {front['time_key']} [{front['unit']}]")
    ax.set_ylabel(f"median {front['energy_key']} [{front.get('energy_unit', 'J')}]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
