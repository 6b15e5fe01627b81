"""The installed layout (package data configs, per-user kernel cache), the cold-compile notice
and the compile-ahead command.

The installed layout is reproduced without pip: the package is copied into a folder with no
pyproject.toml beside it and the configs into ``cubesat_env/configs``, as the wheel installs
them (the wheel itself is tested by `make test-wheel`, .ci/test-wheel).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import cubesat_env
from cubesat_env import _layout
from cubesat_env.config import CONFIG_DIR, ConfigError, load_section

REPO = Path(cubesat_env.__file__).resolve().parents[1]


def _clean_env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME",
                        "CUBESAT_ENV_NUMBA_CACHE", "NUMBA_CACHE_LOCATOR_CLASSES")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """site/cubesat_env (+ site/cubesat_env/configs) laid out as pip installs the wheel."""
    site = tmp_path_factory.mktemp("site")
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    shutil.copytree(REPO / "cubesat_env", site / "cubesat_env", ignore=ignore)
    shutil.copytree(REPO / "configs", site / "cubesat_env" / "configs", ignore=ignore)
    return site


def test_source_checkout_reads_the_repository_configs():
    assert CONFIG_DIR == REPO / "configs"
    data, source = load_section("spacecraft", "3U")
    assert Path(source) == REPO / "configs" / "spacecraft" / "3U.yaml"
    assert data


def test_hyperparams_dir_follows_the_config_dir():
    rl = pytest.importorskip("agents.rl")
    assert rl.HYPERPARAMS_DIR == CONFIG_DIR / "hyperparams"
    assert (rl.HYPERPARAMS_DIR / "ppo.yaml").is_file()


def test_missing_default_says_where_it_looked(tmp_path, monkeypatch):
    from cubesat_env import config

    monkeypatch.setattr(config, "CONFIG_DIR", tmp_path)
    with pytest.raises(ConfigError, match="no default configurations in"):
        load_section("spacecraft", "3U")


def test_installed_layout_reads_package_data_and_caches_per_user(installed, tmp_path):
    """Before: the configs were looked up beside the package (site/configs: 'spacecraft
    configuration not found; known names: []') and the kernels cached inside it. A light
    kernel (cubesat_env.rng) compiles here: the physics modules compile ufuncs at import."""
    from cubesat_env.rng import seed_states, uniform_k

    cache_home = tmp_path / "xdg"
    code = textwrap.dedent("""
        import json, os
        import cubesat_env
        from cubesat_env import _layout
        from cubesat_env.rng import seed_states, uniform_k
        print(json.dumps({"pkg": cubesat_env.__file__, "configs": str(_layout.config_dir()),
                          "cache": os.environ.get("NUMBA_CACHE_DIR"),
                          "u": uniform_k(seed_states(7, 1)[0])}))
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600,
                       env=_clean_env(PYTHONPATH=str(installed), XDG_CACHE_HOME=str(cache_home)))
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    pkg = installed / "cubesat_env"
    assert Path(got["pkg"]).parent == pkg
    assert Path(got["configs"]) == pkg / "configs"
    assert (Path(got["configs"]) / "spacecraft" / "3U.yaml").is_file()
    assert got["u"] == uniform_k(seed_states(7, 1)[0])  # the same kernel, compiled there
    assert Path(got["cache"]) == (cache_home / "cubesat-env" / "numba"
                                  / f"src-{_layout.source_key(pkg)}")
    assert list(Path(got["cache"]).rglob("rng.uniform_k*.nbi"))
    assert not list(installed.rglob("*.nbi")), "numba wrote into the installed package"


def test_configure_rules(tmp_path):
    checkout = tmp_path / "repo"
    (checkout / "cubesat_env").mkdir(parents=True)
    (checkout / "pyproject.toml").write_text("")
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    configure = _layout.configure_numba_cache
    key0 = _layout.source_key(checkout / "cubesat_env")
    assert configure(checkout / "cubesat_env", env) == str(checkout / ".numba_cache"
                                                          / f"src-{key0}")
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    site = tmp_path / "site"
    (site / "cubesat_env").mkdir(parents=True)
    user = tmp_path / "xdg" / "cubesat-env" / "numba"
    key = _layout.source_key(site / "cubesat_env")
    assert configure(site / "cubesat_env", env) == str(user / f"src-{key}")
    assert env["NUMBA_CACHE_DIR"] == str(user / f"src-{key}")
    assert env["NUMBA_CACHE_LOCATOR_CLASSES"] == _layout.LOCATORS
    env = {"NUMBA_CACHE_DIR": "/somewhere"}  # the user's choice wins
    assert configure(site / "cubesat_env", env) is None
    assert env == {"NUMBA_CACHE_DIR": "/somewhere"}
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg"), "CUBESAT_ENV_NUMBA_CACHE": "user"}
    assert configure(checkout / "cubesat_env", env) == str(user / f"src-{key}")  # same source
    env = {"CUBESAT_ENV_NUMBA_CACHE": "users"}
    with pytest.raises(ValueError, match="CUBESAT_ENV_NUMBA_CACHE='users'"):
        configure(checkout / "cubesat_env", env)


def test_checkout_cache_follows_every_source_edit(tmp_path):
    """numba keys a cached function on its own file: a kernel that inlines a callee from
    another file loaded its old machine code after that file was edited, while the checkout's
    cache was one folder (.numba_cache/main, before). Now an edit of any package file gives a
    new cache folder, and the folders of old sources are pruned to the newest
    CHECKOUT_CACHES_KEPT."""
    checkout = tmp_path / "repo"
    pkg = checkout / "cubesat_env"
    (pkg / "envs").mkdir(parents=True)
    (checkout / "pyproject.toml").write_text("")
    (pkg / "envs" / "kernels.py").write_text("def step(): return callee()\n")
    (pkg / "rotations.py").write_text("def callee(): return 1\n")
    dirs = []
    for k in range(5):
        env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
        dirs.append(Path(_layout.configure_numba_cache(pkg, env)))
        assert env["NUMBA_CACHE_DIR"] == str(dirs[-1])
        (dirs[-1] / "cubesat_env").mkdir(parents=True)  # what numba writes there
        dirs[-1].with_name(dirs[-1].name + "-gw0").mkdir()  # a test worker's copy
        for d in (dirs[-1], dirs[-1].with_name(dirs[-1].name + "-gw0")):
            os.utime(d, (1e9 + k, 1e9 + k))  # used in this order
        (pkg / "rotations.py").write_text(f"def callee(): return {k + 2}\n")  # the callee only
    assert len(set(dirs)) == 5 and all(d.parent == checkout / ".numba_cache" for d in dirs)
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    now = Path(_layout.configure_numba_cache(pkg, env))  # a 6th source: keeps it + 2 newest
    kept = sorted(p.name for p in (checkout / ".numba_cache").iterdir())
    assert kept == sorted([dirs[3].name, dirs[3].name + "-gw0", dirs[4].name,
                           dirs[4].name + "-gw0"]), kept
    assert not now.exists()  # numba creates it on its first write
    (pkg / "rotations.py").write_text("def callee(): return 4\n")  # back to dirs[3]'s source
    assert _layout.configure_numba_cache(pkg, {}) == str(dirs[3])


def test_pruning_survives_a_folder_deleted_by_another_process(tmp_path, monkeypatch):
    root = tmp_path / ".numba_cache"
    for name in ("src-aaaa", "src-bbbb", "src-cccc", "src-dddd"):
        (root / name).mkdir(parents=True)
    real_stat, seen = Path.stat, []

    def stat(self, *a, **k):  # src-bbbb vanishes after the listing, before its mtime is read
        if self.name == "src-bbbb":
            seen.append(self)
            if len(seen) > 1:
                raise FileNotFoundError(errno.ENOENT, "deleted meanwhile", str(self))
        return real_stat(self, *a, **k)

    monkeypatch.setattr(Path, "stat", stat)
    gone = _layout.prune_checkout_caches(root / "src-eeee")
    assert len(seen) > 1 and root / "src-bbbb" in gone  # ranked oldest, deleted
    assert len(list(root.iterdir())) == _layout.CHECKOUT_CACHES_KEPT - 1


def test_source_key_follows_the_content_not_the_path(tmp_path):
    a, b = tmp_path / "a" / "cubesat_env", tmp_path / "b" / "cubesat_env"
    for d in (a, b):
        (d / "envs").mkdir(parents=True)
        (d / "__init__.py").write_text("x = 1\n")
        (d / "envs" / "k.py").write_text("y = 2\n")
    (b / "__pycache__").mkdir()
    (b / "__pycache__" / "junk.py").write_text("ignored")
    assert _layout.source_key(a) == _layout.source_key(b)
    (b / "envs" / "k.py").write_text("y = 3\n")
    assert _layout.source_key(a) != _layout.source_key(b)


def test_cluster_workers_of_another_checkout_copy_share_the_cache(tmp_path):
    """The runtime_env agents._ray gives a cluster's workers (issue 19): Ray unpacks the
    checkout (pyproject.toml included) at a new path each job. Before: that copy was a
    writable source checkout, cached in <copy>/.numba_cache/main, a new folder every job."""
    pytest.importorskip("agents")
    from agents._ray import runtime_env
    worker = runtime_env("auto")
    assert worker["working_dir"] == str(REPO)
    assert worker["env_vars"]["CUBESAT_ENV_NUMBA_CACHE"] == "user"
    assert "CUBESAT_ENV_NUMBA_CACHE" not in runtime_env(None)["env_vars"]  # embedded
    dirs = []
    for job in ("job1", "job2"):
        copy = tmp_path / job / "working_dir"
        (copy / "cubesat_env").mkdir(parents=True)
        (copy / "pyproject.toml").write_text("")
        (copy / "cubesat_env" / "k.py").write_text("y = 2\n")
        env = {"XDG_CACHE_HOME": str(tmp_path / "xdg"), **worker["env_vars"]}
        dirs.append(_layout.configure_numba_cache(copy / "cubesat_env", env))
    assert dirs[0] == dirs[1]
    assert Path(dirs[0]).parent == tmp_path / "xdg" / "cubesat-env" / "numba"


_HITS = textwrap.dedent("""
    import json
    import cubesat_env
    from cubesat_env.rng import seed_states, uniform_k
    u = uniform_k(seed_states(7, 1)[0])
    print(json.dumps({"pkg": cubesat_env.__file__, "u": u,
                      "hits": sum(uniform_k.stats.cache_hits.values()),
                      "misses": sum(uniform_k.stats.cache_misses.values())}))
""")


def _numba_version() -> tuple[int, int]:
    import numba
    return tuple(int(x) for x in numba.__version__.split(".")[:2])


@pytest.mark.skipif(_numba_version() < (0, 68), reason="NUMBA_CACHE_LOCATOR_CLASSES and "
                    "content-hash source stamps are numba >= 0.68")
def test_a_copy_of_the_source_at_another_path_loads_the_kernels_from_the_cache(tmp_path):
    """Two copies of the same source at different paths (two Ray jobs' working_dir; an
    installed package reinstalled elsewhere) share the per-user cache: the second compiles
    nothing. Before: numba keyed the cache folder on the source's absolute path, so the
    second copy compiled every kernel again (hits 0, misses 1 here)."""
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    runs = []
    for job in ("job1", "job2"):
        copy = tmp_path / job / "working_dir"
        shutil.copytree(REPO / "cubesat_env", copy / "cubesat_env", ignore=ignore)
        shutil.copy(REPO / "pyproject.toml", copy / "pyproject.toml")
        r = subprocess.run([sys.executable, "-c", _HITS], cwd=copy, capture_output=True,
                           text=True, timeout=600,
                           env=_clean_env(PYTHONPATH=str(copy), CUBESAT_ENV_NUMBA_CACHE="user",
                                          XDG_CACHE_HOME=str(tmp_path / "xdg")))
        assert r.returncode == 0, r.stderr
        runs.append(json.loads(r.stdout.strip().splitlines()[-1]))
        assert Path(runs[-1]["pkg"]).parent == copy / "cubesat_env"
    assert (runs[0]["hits"], runs[0]["misses"]) == (0, 1)  # compiled in job 1
    assert (runs[1]["hits"], runs[1]["misses"]) == (1, 0)  # loaded in job 2
    assert runs[0]["u"] == runs[1]["u"]


def _notice_run(module_dir: Path, cache: Path) -> str:
    code = textwrap.dedent("""
        from cubesat_env._jit_notice import compile_notice
        from mod import f
        with compile_notice("f") as n:
            f(1.0)
        with compile_notice("f again") as m:
            f(2.0)
        print(n.compiled, m.compiled)
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=module_dir, capture_output=True,
                       text=True, timeout=300,
                       env=_clean_env(PYTHONPATH=f"{module_dir}{os.pathsep}{REPO}",
                                      NUMBA_CACHE_DIR=str(cache)))
    assert r.returncode == 0, r.stderr
    return r.stdout.strip().splitlines()[-1], r.stderr


def test_cold_compile_is_announced_and_a_cached_one_is_silent(tmp_path):
    (tmp_path / "mod.py").write_text("from numba import njit\n\n\n@njit(cache=True)\n"
                                     "def f(x):\n    return 2.0 * x\n")
    out, err = _notice_run(tmp_path, tmp_path / "cache")
    assert out == "True False"
    lines = [ln for ln in err.splitlines() if ln.startswith("cubesat_env:")]
    assert len(lines) == 2, err
    assert lines[0].startswith("cubesat_env: compiling f (") and "cubesat_env.compile" in lines[0]
    assert lines[1].startswith("cubesat_env: compiled f in ") and lines[1].endswith(" s")
    out, err = _notice_run(tmp_path, tmp_path / "cache")  # a new process: from the disk cache
    assert out == "False False"
    assert "cubesat_env:" not in err


def test_compile_command_help_and_where():
    r = subprocess.run([sys.executable, "-m", "cubesat_env.compile", "--help"], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "--variants" in r.stdout and "--tasks" in r.stdout
    r = subprocess.run([sys.executable, "-m", "cubesat_env.compile", "--where"], cwd=REPO,
                       capture_output=True, text=True, timeout=120,
                       env=_clean_env(NUMBA_CACHE_DIR="/tmp/x-numba"))
    assert r.returncode == 0 and r.stdout.strip() == "/tmp/x-numba"
