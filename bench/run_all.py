#!/usr/bin/env python
"""Run the benchmark suite, print one table and write bench/results.md.

Runs, each in a fresh subprocess (so that no two share numba thread pools or caches in memory):
``bench_throughput.py`` (single env vs CartPole, vector env and SB3 adapter at N = 1 ... 8192,
kernel floor), ``bench_threads.py`` (threaded vs one-thread step, quiet and with one core busy,
for each OpenMP wait policy), ``bench_memory.py`` (peak RSS at N = 1 and 8192) and, when
Basilisk is importable by ``--bsk-python`` (default: this interpreter), ``bench_basilisk.py``
(agreement and speed against Basilisk); with ``--modules`` also the per-module scripts
(bench_dynamics, bench_simulator, bench_magnetic, bench_determination, bench_estimation,
bench_envs), whose output is appended to the results file. Every speed figure is a ratio of two
timings measured in the same process; the machine, versions, load and date are recorded with
the results.

    python bench/run_all.py [--quick] [--bsk-python PATH | --no-basilisk] [--modules]
                            [--out bench/results.md]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from _timing import with_resets  # noqa: E402  (bench/ helper, no heavy imports)

MODULE_SCRIPTS = ("bench_dynamics.py", "bench_simulator.py", "bench_magnetic.py",
                  "bench_determination.py", "bench_estimation.py", "bench_envs.py")


def _run_json(python: str, script: str, args: list[str]) -> tuple[dict, str]:
    """Run bench/<script> with --json; returns (figures, its stdout report)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "out.json")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            filter(None, [ROOT, os.environ.get("PYTHONPATH")])))
        proc = subprocess.run([python, os.path.join(HERE, script), *args, "--json", path],
                              cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{script} failed with exit status {proc.returncode}")
        if not os.path.exists(path):  # a clean skip writes no JSON
            return {"skipped": proc.stdout.strip()}, proc.stdout
        with open(path) as f:
            return json.load(f), proc.stdout


def _bsk_importable(python: str) -> tuple[bool, str]:
    code = "import Basilisk, importlib.metadata as m; print(m.version('bsk'))"
    try:
        out = subprocess.run([python, "-c", code], capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return False, repr(exc)
    if out.returncode:
        return False, (out.stderr.strip().splitlines() or ["import failed"])[-1]
    return True, out.stdout.strip()


def machine() -> dict:
    """CPU model, cores, load, versions and date of this run."""
    import gymnasium
    import numba
    import numpy

    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"cpu": cpu, "cores": os.cpu_count(), "load_1_5_15": [round(x, 2) for x in load],
            "python": platform.python_version(), "numpy": numpy.__version__,
            "numba": numba.__version__, "gymnasium": gymnasium.__version__,
            "platform": platform.platform(),
            "date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def table_rows(thr: dict, mem: dict, bsk: dict, thd: dict | None = None
               ) -> list[tuple[str, str, str]]:
    """(figure, value, ratio) rows of the summary table."""
    rows = []
    cart = thr["cartpole_steps_s"]
    rows.append(("CartPole-v1 single env (reference)", f"{cart:,.0f} steps/s", "1x"))
    for env_id, d in thr["ids"].items():
        p = d["control_period_s"]
        s = d["single_steps_s"]
        rows.append((f"{env_id} single env ({p:g} s step)",
                     f"{s:,.0f} steps/s = {s * p:,.0f} sim s/s", f"{s / cart:.2f}x CartPole"))
        for n, v in d["vector"].items():
            b = d["sb3"][n]
            f = d["floor"][n]
            sb3 = f"; SB3 {b:,.0f}" if b is not None else ""
            rows.append((f"{env_id} N={n} vector env{' / SB3' if b is not None else ''}",
                         f"{v:,.0f}{sb3} env-steps/s", f"{v / s:.1f}x single env"))
            if int(n) >= 1024:
                sus = with_resets(v, d["lane_reset_s"], d["episode_steps"])
                rows.append((f"{env_id} N={n} vector env, resets amortised",
                             f"{sus:,.0f} env-steps/s",
                             f"{d['lane_reset_s'] * 1e6:.0f} us per lane reset, once per "
                             f"{d['episode_steps']:,.0f} steps"))
            rows.append((f"{env_id} N={n} kernel floor",
                         f"core {f['core_steps_s']:,.0f} vs bare RK4 "
                         f"{f['bare_rk4_steps_s']:,.0f} steps/s", f"core costs {f['ratio']:.1f}x"))
    for name, c in (thd or {}).get("configs", {}).items():
        for env_id, d in c["ids"].items():
            a, b = d["as is"], d["one core busy"]
            rows.append((f"{env_id} N={thd['lanes']} threaded / one thread, {name} "
                         f"({c['threading_layer']}, {c['omp_wait_policy']})",
                         f"{a['ratio']:.2f}x as is (load {a['load_1min']:.1f}), "
                         f"{b['ratio']:.2f}x one core busy (load {b['load_1min']:.1f})",
                         f"{c['threads']} threads"))
    for name, c in mem.get("cases", {}).items():
        rows.append((f"peak RSS {name}", f"{c['peak_mib']:.0f} MiB",
                     f"+{c['over_imports_mib']:.0f} MiB over imports "
                     f"({mem['imports_mib']:.0f} MiB)"))
    if "skipped" in bsk:
        rows.append(("Basilisk", "skipped", bsk["skipped"][:80]))
        return rows
    for key, name in (("a", "(a) tumble"), ("b", "(b) wheel torques, 0.1 s hold"),
                      ("c", "(c) 1 s hold, stepped"), ("b_chaotic", "(b*) chaotic torques")):
        d = bsk[key]
        rows.append((f"vs Basilisk {bsk['bsk_version']} {name}",
                     f"att {d['att_rad']:.1e} rad, rate {d['rate_rad_s']:.1e} rad/s",
                     f"wheel {d['wheel_rel']:.1e} rel, pos {d['pos_m']:.1e} m, "
                     f"cond {d['cond_rad']:.1e} rad"))
    ref = bsk["bsk_stepped_1s_s_per_sim_s"]
    for key, name in (("bsk_batch_s_per_sim_s", "Basilisk one ExecuteSimulation"),
                      ("bsk_stepped_1s_s_per_sim_s", "Basilisk stepped per 1 s"),
                      ("ours_propagate_s_per_sim_s", "ours sim_propagate one call"),
                      ("env_s_per_sim_s", "ours gym.make Pointing-v0"),
                      ("core_n1_s_per_sc_sim_s", "ours BatchCore.step N=1"),
                      ("core_n1024_s_per_sc_sim_s", "ours BatchCore.step N=1024 per sc")):
        rows.append((f"speed: {name}", f"{bsk[key] * 1e6:,.1f} us per sim s",
                     f"{ref / bsk[key]:.1f}x Basilisk stepped"))
    return rows


def render_table(rows) -> tuple[str, str]:
    """(plain text, markdown) renderings of the rows."""
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    text = "\n".join(f"{a:<{w0}}  {b:<{w1}}  {c}" for a, b, c in rows)
    md = "| figure | value | ratio / note |\n|---|---|---|\n" + "\n".join(
        f"| {a} | {b} | {c} |" for a, b, c in rows)
    return text, md


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="short run: 0.3 s per throughput figure, memory for Pointing-v0 only,\n"
                         "Basilisk over 0.1 orbit")
    ap.add_argument("--bsk-python", metavar="PATH", default=sys.executable,
                    help="interpreter with Basilisk (bsk) and this project installed\n"
                         "(default: this one); skipped when it cannot import Basilisk")
    ap.add_argument("--no-basilisk", action="store_true", help="skip the Basilisk comparison")
    ap.add_argument("--modules", action="store_true",
                    help="also run the per-module scripts and append their output")
    ap.add_argument("--out", default=os.path.join(HERE, "results.md"),
                    help="results file (default bench/results.md)")
    args = ap.parse_args(argv)
    mach = machine()
    q = ["--quick"] if args.quick else []
    print(f"[run_all] {mach['cpu']}, {mach['cores']} cores, load {mach['load_1_5_15']}",
          file=sys.stderr, flush=True)
    thr, thr_txt = _run_json(sys.executable, "bench_throughput.py", q)
    thd, thd_txt = _run_json(sys.executable, "bench_threads.py", q)
    mem, mem_txt = _run_json(sys.executable, "bench_memory.py",
                             ["--ids", "pointing"] if args.quick else [])
    if args.no_basilisk:
        bsk, bsk_txt = {"skipped": "--no-basilisk"}, ""
    else:
        ok, why = _bsk_importable(args.bsk_python)
        if ok:
            bsk, bsk_txt = _run_json(args.bsk_python, "bench_basilisk.py", q)
            mach["bsk"] = why
        else:
            bsk, bsk_txt = {"skipped": f"Basilisk not importable by {args.bsk_python}: {why}"}, ""
    modules = []
    if args.modules:
        for script in MODULE_SCRIPTS:
            print(f"[run_all] {script} ...", file=sys.stderr, flush=True)
            out = subprocess.run([sys.executable, os.path.join(HERE, script)], cwd=ROOT,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            modules.append((script, out.stdout))
    mach["load_end_1_5_15"] = [round(x, 2) for x in os.getloadavg()]
    text, md = render_table(table_rows(thr, mem, bsk, thd))
    print(text)
    head = (f"# Benchmark results\n\nWritten by `python bench/run_all.py{' --quick' * args.quick}`"
            f" on {mach['date_utc']}.\n\n"
            f"Machine: {mach['cpu']}, {mach['cores']} cores, {mach['platform']}; load average "
            f"{mach['load_1_5_15']} at start, {mach['load_end_1_5_15']} at end (a load above "
            f"the core count means the machine was shared and absolute timings are inflated; "
            f"the ratios are measured side by side in one process).\n"
            f"Versions: Python {mach['python']}, numpy {mach['numpy']}, numba {mach['numba']}, "
            f"gymnasium {mach['gymnasium']}, bsk {mach.get('bsk', 'not installed')}.\n\n"
            "Method: see docs/simulator_benchmarks.md.\n\n## Summary\n\n")
    body = [head, md, "\n\n## Throughput\n\n```\n", thr_txt.strip(),
            "\n```\n\n## Threads\n\n```\n", thd_txt.strip(), "\n```\n\n## Memory\n\n```\n",
            mem_txt.strip(), "\n```\n\n## Basilisk\n\n```\n",
            (bsk_txt.strip() or bsk.get("skipped", "")), "\n```\n"]
    for script, out in modules:
        body += [f"\n## {script}\n\n```\n", out.strip(), "\n```\n"]
    with open(args.out, "w") as f:
        f.write("".join(body))
    print(f"[run_all] wrote {os.path.relpath(args.out, ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
