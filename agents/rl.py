"""Reinforcement-learning agents (stable-baselines3 PPO / SAC, sb3-contrib TQC: agents.algos):
the hyperparameter files and loading trained policies from run folders (written by
``train.py``), including frame-stacked policies and residual agents (agents.residual).

Hyperparameter files (``configs/hyperparams/<algo>.yaml``) are rl-baselines3-zoo files that
rl-zoo3 reads as they are: an env id (of the task registry, :mod:`cubesat_env.tasks`) or
``"default"`` maps to the algorithm's settings, and the env's entry is used if there is one,
else ``default`` (rl-zoo3's rule; entries share settings through YAML anchors, ``<<:
*default``). ``policy_kwargs`` and ``normalize`` may be the Python strings rl-zoo3 evaluates
(``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``); here they are parsed, never evaluated.
Settings only ``train.py`` reads (evaluation, checkpoints, logging, torch threads) live in the
file's ``train.py`` entry, which rl-zoo3 ignores: its ``default`` merged under the env id's
entry, key by key.

Every key is checked: an unknown key or a bad value raises
:class:`cubesat_env.config.ConfigError` naming the file, the entry and the key. Numbers may be
spelled any usual way (``1e-3``, ``1E-3``, ``3e4``, ``1_000``, ``.5``; YAML 1.1 would read
``1e-3`` as a string), in the files and in ``--hyperparams``.

``load_agent(path)`` returns an :class:`RLAgent` with SB3's ``predict`` that applies the saved
VecNormalize observation statistics itself, so it acts on raw observations of any front end
(single env, native vector env, SB3 adapter).
"""

from __future__ import annotations

import ast
import copy
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cubesat_env.config import CONFIG_DIR, ConfigError
from cubesat_env.tasks import ENV_IDS as REGISTERED_IDS

from .algos import ALGOS, OFF_POLICY, algo_class

#: configs/hyperparams of the source checkout, or the installed package's copy of it
HYPERPARAMS_DIR = CONFIG_DIR / "hyperparams"
#: the env ids an entry may name: the task registry's
ENV_IDS = REGISTERED_IDS
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")
#: a number as people write it: 3, -2.5, .5, 5., 1e-3, 1E-3, 3e4, 1_000, 2.5e+06
_NUMBER = r"[-+]?(?:[0-9](?:_?[0-9])*(?:\.(?:[0-9](?:_?[0-9])*)?)?|\.[0-9](?:_?[0-9])*)" \
    r"(?:[eE][-+]?[0-9](?:_?[0-9])*)?"
_NUMBER_RE = re.compile(f"^{_NUMBER}$")
_LIN = re.compile(f"^lin_({_NUMBER})$")
_AUTO = re.compile(f"^auto_({_NUMBER})$")
#: section of a hyperparameter file that only train.py reads (rl-zoo3 ignores it)
PROJECT_ENTRY = "train.py"


def parse_number(text: str) -> float | int:
    """A number spelled any usual way -> int (no point, no exponent) or float; ValueError
    otherwise (``inf`` and ``nan`` are not numbers here)."""
    t = text.strip()
    if not _NUMBER_RE.match(t):
        raise ValueError(f"{text!r} is not a number")
    t = t.replace("_", "")
    return int(t) if re.fullmatch(r"[-+]?[0-9]+", t) else float(t)


class _Loader(yaml.SafeLoader):
    """YAML 1.1 (PyYAML) plus the YAML 1.2 float spellings it reads as strings (1e-3, 3e4,
    1.0e3): every spelling of _NUMBER loads as a number."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9](?:_?[0-9])*(?:\.(?:[0-9](?:_?[0-9])*)?)?|\.[0-9](?:_?[0-9])*)"
               r"[eE][-+]?[0-9](?:_?[0-9])*$"),
    list("-+0123456789."))


def load_yaml(text: str):
    """yaml.safe_load with every number spelling read as a number (see _Loader)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


def read_yaml_file(path: Path, source: str, what: str, loads=load_yaml) -> Any:
    """The parsed YAML of the file ``path`` (``loads``: a text -> data parser); ConfigError
    naming ``source`` if the file is missing ("no such <what>") or not valid YAML."""
    try:
        return loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such {what}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{source}: not valid YAML: {e}") from None

# ---------------------------------------------------------------------------------------------
# value checks: each returns the normalised value or raises ValueError(message)


def _num(lo=None, hi=None, integer=False, lo_open=False):
    def check(v):
        if isinstance(v, str):
            try:
                v = parse_number(v)
            except ValueError:
                pass
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"expected a {'integer' if integer else 'number'}, got {v!r}")
        if integer and (not float(v).is_integer()):
            raise ValueError(f"expected an integer, got {v!r}")
        v = int(v) if integer else float(v)
        if not np.isfinite(v):
            raise ValueError(f"must be finite, got {v!r}")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise ValueError(f"must be {'>' if lo_open else '>='} {lo}, got {v!r}")
        if hi is not None and v > hi:
            raise ValueError(f"must be <= {hi}, got {v!r}")
        return v
    return check


def _bool(v):
    if not isinstance(v, bool):
        raise ValueError(f"expected true or false, got {v!r}")
    return v


def _optional(check):
    return lambda v: None if v is None else check(v)


def _schedule(lo: float, hi: float):
    """A constant or "lin_<x>" (linear from x at the start to 0 at the end)."""
    num = _num(lo, hi, lo_open=True)

    def check(v):
        if isinstance(v, str):
            m = _LIN.match(v.strip())
            if not m:
                if _NUMBER_RE.match(v.strip()):
                    return num(v)
                raise ValueError(f"expected a number or 'lin_<x>', got {v!r}")
            try:
                x = num(m.group(1))
            except ValueError as e:
                raise ValueError(f"{v!r}: {e}") from None
            return f"lin_{x!r}"  # rl-zoo3 splits at the one "_": no digit separators
        return num(v)
    return check


def _choice(*allowed):
    def check(v):
        if v not in allowed:
            raise ValueError(f"{v!r} is not one of {list(allowed)}")
        return v
    return check


def _layers(v):
    if (not isinstance(v, list) or not v or
            not all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 4096 for x in v)):
        raise ValueError(f"expected a non-empty list of layer widths (1-4096), got {v!r}")
    return list(v)


def _net_arch(v):
    if isinstance(v, dict):
        bad = set(v) - {"pi", "vf", "qf"}
        if bad:
            raise ValueError(f"unknown head(s) {sorted(bad)}; allowed: ['pi', 'qf', 'vf']")
        return {k: _layers(x) for k, x in v.items()}
    return _layers(v)


def _ent_coef_sac(v):
    if isinstance(v, str):
        if v == "auto":
            return v
        m = _AUTO.match(v.strip())
        if m:
            return f"auto_{_num(0.0, 10.0, lo_open=True)(m.group(1))!r}"
        if _NUMBER_RE.match(v.strip()):
            return _num(0.0, 10.0)(v)
        raise ValueError(f"expected a number, 'auto' or 'auto_<init>', got {v!r}")
    return _num(0.0, 10.0)(v)


def _train_freq(v):
    if isinstance(v, int) and not isinstance(v, bool) and v >= 1:
        return v
    if (isinstance(v, list) and len(v) == 2 and isinstance(v[0], int) and v[0] >= 1
            and v[1] in ("step", "episode")):
        return list(v)
    raise ValueError(f"expected a positive integer or [n, 'step'|'episode'], got {v!r}")


def _dict_of(schema: dict):
    def check(v):
        if v is None:
            return {}
        if not isinstance(v, dict):
            raise ValueError(f"expected a mapping, got {v!r}")
        out = {}
        for k, x in v.items():
            if k not in schema:
                raise _KeyErr(k, f"unknown key; allowed: {sorted(schema)}")
            try:
                out[k] = schema[k](x)
            except _KeyErr as e:
                raise _KeyErr(f"{k}.{e.key}", e.msg) from None
            except ValueError as e:
                raise _KeyErr(k, str(e)) from None
        return out
    return check


class _KeyErr(ValueError):
    def __init__(self, key, msg):
        super().__init__(msg)
        self.key, self.msg = key, msg


def _env_kwargs(v):
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise ValueError(f"expected a mapping of env kwargs, got {v!r}")
    allowed = {"spacecraft", "orbit", "task_config", "overrides", "observation_source"}
    bad = set(v) - allowed
    if bad:
        raise ValueError(f"unknown env kwarg(s) {sorted(bad)}; allowed: {sorted(allowed)}")
    return copy.deepcopy(v)


#: torch.nn activations by the name used here (the value rl-zoo3's strings spell nn.<Class>)
_NN_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu", "ELU": "elu", "LeakyReLU": "leaky_relu",
                   "GELU": "gelu", "SiLU": "silu"}


def parse_python_literal(text: str) -> Any:
    """The Python expressions rl-zoo3 ``eval``s in ``policy_kwargs`` / ``normalize``, parsed
    without evaluating anything: ``dict(k=v, ...)``, ``{...}``, lists, tuples, numbers, strings,
    True/False/None and ``nn.<Activation>`` (returned as its name here, e.g. "relu")."""
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as e:
        raise ValueError(f"{text!r} is not a Python expression: {e.msg}") from None

    def ev(n):
        if isinstance(n, ast.Constant) and (n.value is None or isinstance(
                n.value, (bool, int, float, str))):
            return n.value
        if (isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd))
                and isinstance(n.operand, ast.Constant)
                and isinstance(n.operand.value, (int, float))
                and not isinstance(n.operand.value, bool)):
            return -n.operand.value if isinstance(n.op, ast.USub) else n.operand.value
        if isinstance(n, (ast.List, ast.Tuple)):
            return [ev(e) for e in n.elts]
        if isinstance(n, ast.Dict) and None not in n.keys:
            return {ev(k): ev(v) for k, v in zip(n.keys, n.values)}
        if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "dict"
                and not n.args and all(k.arg for k in n.keywords)):
            return {k.arg: ev(k.value) for k in n.keywords}
        if isinstance(n, ast.Attribute) and ast.unparse(n.value) in ("nn", "th.nn",
                                                                     "torch.nn"):
            if n.attr in _NN_ACTIVATIONS:
                return _NN_ACTIVATIONS[n.attr]
            raise ValueError(f"{ast.unparse(n)}: not one of the activations "
                             f"{['nn.' + a for a in _NN_ACTIVATIONS]}")
        raise ValueError(f"{ast.unparse(n)!r} in {text!r}: only dict(...), lists, numbers, "
                         "strings, True/False/None and nn.<Activation> are allowed")
    return ev(tree)


def _literal_or_mapping(check):
    """A mapping, or rl-zoo3's string form of one ("dict(...)"), checked by check."""
    def wrapped(v):
        if isinstance(v, str):
            v = parse_python_literal(v)
            if not isinstance(v, dict):
                raise ValueError(f"expected dict(...), got {v!r}")
        return check(v)
    return wrapped


def _activation(v):
    """A name (tanh, relu, ...) or rl-zoo3's nn.<Class> -> the name."""
    if isinstance(v, str) and v.split(".")[-1] in _NN_ACTIVATIONS:
        return _NN_ACTIVATIONS[v.split(".")[-1]]
    return _choice(*ACTIVATIONS)(v)


_NORMALIZE = _dict_of({"norm_obs": _bool, "norm_reward": _bool,
                       "clip_obs": _num(0.0, 1e6, lo_open=True),
                       "clip_reward": _num(0.0, 1e6, lo_open=True),
                       "epsilon": _num(0.0, 1.0, lo_open=True)})


def _normalize(v):
    """rl-zoo3's forms: true/false, VecNormalize's kwargs as a mapping or as a "dict(...)"
    string -> VecNormalize kwargs with norm_obs / norm_reward explicit (VecNormalize's default
    for both is True)."""
    if isinstance(v, bool):
        return {"norm_obs": v, "norm_reward": v}
    out = _literal_or_mapping(_NORMALIZE)(v)
    return {"norm_obs": True, "norm_reward": True, **out}


_POLICY_COMMON = {"net_arch": _net_arch, "activation_fn": _activation,
                  "log_std_init": _num(-20.0, 5.0)}
#: the algorithm keys both tools read (rl-zoo3 itself handles n_envs, n_timesteps, normalize,
#: env_kwargs; the rest go to the SB3 constructor)
_COMMON = {
    "n_envs": _num(1, 65536, integer=True),
    "n_timesteps": _num(1, 1e12, integer=True),
    "policy": _choice("MlpPolicy"),
    "learning_rate": _schedule(0.0, 1.0),
    "gamma": _num(0.0, 1.0, lo_open=True),
    "normalize": _normalize,
    "env_kwargs": _env_kwargs,
    "use_sde": _bool,
    "sde_sample_freq": _num(-1, 1e9, integer=True),
    # rl-zoo3's key: VecFrameStack of the last frame_stack (normalised) observations
    "frame_stack": _num(1, 64, integer=True),
}
#: the train.py entry (project-only settings; rl-zoo3 would pass them to the constructor)
PROJECT_SCHEMA = {
    "eval_freq_steps": _num(0, 1e12, integer=True),
    "eval_episodes": _num(1, 100000, integer=True),
    "eval_seed": _num(0, 2**31, integer=True),
    "checkpoint_freq_steps": _num(0, 1e12, integer=True),
    "log_freq_steps": _num(0, 1e12, integer=True),
    "torch_threads": _num(1, 256, integer=True),
}
SCHEMAS: dict[str, dict[str, Any]] = {
    "ppo": {**_COMMON,
            "policy_kwargs": _literal_or_mapping(_dict_of({**_POLICY_COMMON,
                                                           "ortho_init": _bool})),
            "n_steps": _num(1, 1e7, integer=True),
            "batch_size": _num(1, 1e8, integer=True),
            "n_epochs": _num(1, 1000, integer=True),
            "gae_lambda": _num(0.0, 1.0),
            "clip_range": _schedule(0.0, 10.0),
            "clip_range_vf": _optional(_schedule(0.0, 1e6)),
            "normalize_advantage": _bool,
            "ent_coef": _num(0.0, 10.0),
            "vf_coef": _num(0.0, 100.0),
            "max_grad_norm": _num(0.0, 1e6, lo_open=True),
            "target_kl": _optional(_num(0.0, 10.0, lo_open=True))},
    "sac": {**_COMMON,
            "policy_kwargs": _literal_or_mapping(_dict_of({
                **_POLICY_COMMON, "use_expln": _bool,
                "n_critics": _num(1, 10, integer=True)})),
            "buffer_size": _num(1, 1e8, integer=True),
            "learning_starts": _num(0, 1e9, integer=True),
            "batch_size": _num(1, 1e7, integer=True),
            "tau": _num(0.0, 1.0, lo_open=True),
            "train_freq": _train_freq,
            "gradient_steps": _num(-1, 1e6, integer=True),
            "ent_coef": _ent_coef_sac,
            "target_update_interval": _num(1, 1e9, integer=True),
            "target_entropy": lambda v: v if v == "auto" else _num(-1e6, 1e6)(v)},
}
#: TQC (sb3-contrib): SAC's keys, quantile critics (n_quantiles, n_critics per policy) and
#: the quantiles dropped per critic from the target (top_quantiles_to_drop_per_net)
SCHEMAS["tqc"] = {**SCHEMAS["sac"],
                  "policy_kwargs": _literal_or_mapping(_dict_of({
                      **_POLICY_COMMON, "use_expln": _bool,
                      "n_critics": _num(1, 10, integer=True),
                      "n_quantiles": _num(1, 1000, integer=True)})),
                  "top_quantiles_to_drop_per_net": _num(0, 1000, integer=True)}
#: keys handled by train.py, not passed to the SB3 constructor
TRAIN_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "frame_stack",
              *PROJECT_SCHEMA)
_MERGED = ("policy_kwargs", "normalize", "env_kwargs")


def check_entry(algo: str, entry: Any, source: str, env_key: str,
                part: str = "all") -> dict:
    """Validate one entry (a mapping of settings); ConfigError names source/entry/key.
    part: "algo" (an algorithm entry of a file), "project" (the train.py entry) or "all"
    (command-line overrides: either kind)."""
    if algo not in SCHEMAS:
        raise ConfigError(f"{source}: algo {algo!r} is not one of {list(ALGOS)}")
    if not isinstance(entry, dict):
        raise ConfigError(f"{source}: {env_key}: expected a mapping of hyperparameters, got "
                          f"{type(entry).__name__}")
    schema = {"algo": SCHEMAS[algo], "project": PROJECT_SCHEMA,
              "all": {**SCHEMAS[algo], **PROJECT_SCHEMA}}[part]
    out = {}
    for k, v in entry.items():
        if k not in schema:
            if part == "algo" and k in PROJECT_SCHEMA:
                raise ConfigError(f"{source}: {env_key}: {k}: a train.py setting, not an "
                                  f"{algo} hyperparameter (rl-zoo3 would pass it to the "
                                  f"{algo.upper()} constructor): put it in the "
                                  f"{PROJECT_ENTRY!r} entry")
            what = "train.py setting" if part == "project" else f"{algo} hyperparameter"
            raise ConfigError(f"{source}: {env_key}: {k}: unknown {what}; "
                              f"allowed: {sorted(schema)}")
        try:
            out[k] = schema[k](v)
        except _KeyErr as e:
            raise ConfigError(f"{source}: {env_key}: {k}.{e.key}: {e.msg}") from None
        except ValueError as e:
            raise ConfigError(f"{source}: {env_key}: {k}: {e}") from None
    return out


def load_hyperparams_file(algo: str, path: str | Path | None = None) -> tuple[dict, str]:
    """The whole file {entry: validated dict} and its source name; the train.py entry is
    {PROJECT_ENTRY: {"default" or env id: validated dict}}."""
    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yaml"
    source = str(path)
    data = read_yaml_file(path, source, "hyperparameter file")
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of env id -> hyperparameters")
    out: dict[str, Any] = {}
    for key, entry in data.items():
        if key == PROJECT_ENTRY:
            if not isinstance(entry or {}, dict):
                raise ConfigError(f"{source}: {key}: expected a mapping of 'default' / env "
                                  f"id -> train.py settings")
            proj = {}
            for sub, e in (entry or {}).items():
                if sub != "default" and sub not in ENV_IDS:
                    raise ConfigError(f"{source}: {key}: {sub}: unknown entry; allowed: "
                                      f"{['default', *ENV_IDS]}")
                proj[sub] = check_entry(algo, e or {}, source, f"{key}: {sub}", "project")
            out[key] = proj
            continue
        if key != "default" and key not in ENV_IDS:
            raise ConfigError(f"{source}: {key}: unknown entry; allowed: "
                              f"{['default', *ENV_IDS, PROJECT_ENTRY]}")
        out[key] = check_entry(algo, entry or {}, source, key, "algo")
    return out, source


def _deep_merge(base: dict, top: dict) -> dict:
    """top over base, nested mappings merged key by key (anything else in top replaces)."""
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(out.get(k), dict) and isinstance(v, dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def merge(base: dict, top: dict) -> dict:
    """top over base; the mapping-valued keys merge: policy_kwargs and normalize key by key,
    env_kwargs at every depth (``--env-kwargs overrides.task.reward.effort=0.1`` keeps an
    entry's ``overrides.task.reward.terminal``; it replaced the whole ``overrides`` before)."""
    out = copy.deepcopy(base)
    for k, v in top.items():
        if k == "env_kwargs" and isinstance(out.get(k), dict) and isinstance(v, dict):
            out[k] = _deep_merge(out[k], v)
        elif k in _MERGED and isinstance(out.get(k), dict) and isinstance(v, dict):
            out[k] = {**out[k], **copy.deepcopy(v)}
        else:
            out[k] = copy.deepcopy(v)
    return out


def parse_overrides(pairs: list[str], source: str = "--hyperparams") -> dict:
    """["key=value", "policy_kwargs.net_arch=[32,32]"] -> nested dict; values parsed as YAML
    (every number spelling a number, see load_yaml)."""
    out: dict = {}
    for p in pairs:
        if "=" not in p:
            raise ConfigError(f"{source}: {p!r}: expected key=value")
        key, val = p.split("=", 1)
        try:
            value = load_yaml(val)
        except yaml.YAMLError:
            value = val
        parts = key.strip().split(".")
        d = out
        for part in parts[:-1]:
            d = d.setdefault(part, {})
            if not isinstance(d, dict):
                raise ConfigError(f"{source}: {key}: {part} is not a mapping")
        d[parts[-1]] = value
    return out


def resolve_hyperparams(algo: str, env_id: str, overrides: dict | None = None,
                        path: str | Path | None = None) -> tuple[dict, dict]:
    """The env id's entry (else "default", as rl-zoo3 picks it), plus the train.py entry's
    default <- env id settings, then the overrides, validated. Returns (hyperparams, sources)
    where sources says which file/entries supplied the result."""
    if env_id not in ENV_IDS:
        raise ConfigError(f"<args>: env: {env_id!r} is not one of {list(ENV_IDS)}")
    table, source = load_hyperparams_file(algo, path)
    entry = env_id if env_id in table else "default"
    if entry not in table:
        raise ConfigError(f"{source}: no entry for {env_id} and no 'default' entry")
    proj_table = table.get(PROJECT_ENTRY, {})
    hp = {**proj_table.get("default", {}), **proj_table.get(env_id, {}),
          **copy.deepcopy(table[entry])}
    entries = [entry] + [f"{PROJECT_ENTRY}: {e}" for e in ("default", env_id)
                         if e in proj_table]
    if overrides:
        checked = check_entry(algo, overrides, "<--hyperparams>", env_id)
        # dotted keys (a mapping) merge into the entry's value; a whole value (rl-zoo3's
        # "dict(...)" string, true/false) replaces it
        hp = merge(hp, {k: v for k, v in checked.items() if isinstance(overrides[k], dict)})
        hp.update({k: v for k, v in checked.items() if not isinstance(overrides[k], dict)})
    for k in ("n_envs", "n_timesteps"):
        if k not in hp:
            raise ConfigError(f"{source}: {entry}: {k}: required")
    return hp, {"file": source, "entries": entries, "overrides": overrides or {}}


def lin_schedule(v: Any):
    """A float or an SB3 schedule (progress_remaining 1 -> 0) from "lin_<x>"."""
    if isinstance(v, str):
        x = float(parse_number(_LIN.match(v).group(1)))
        return lambda progress_remaining: progress_remaining * x
    return v


def activation_fn(name: str):
    import torch.nn as nn
    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU,
            "gelu": nn.GELU, "silu": nn.SiLU}[name]


def sb3_kwargs(algo: str, hp: dict) -> dict:
    """Constructor kwargs for PPO/SAC/TQC from resolved hyperparameters."""
    kw = {k: v for k, v in hp.items() if k not in TRAIN_KEYS}
    pk = dict(kw.pop("policy_kwargs", {}) or {})
    if "activation" in pk:  # the name before rl-zoo3's activation_fn (older run folders)
        pk["activation_fn"] = pk.pop("activation")
    if "activation_fn" in pk:
        pk["activation_fn"] = activation_fn(pk["activation_fn"])
    kw["policy_kwargs"] = pk
    for k in ("learning_rate", "clip_range", "clip_range_vf"):
        if k in kw and kw[k] is not None:
            kw[k] = lin_schedule(kw[k])
    if algo in OFF_POLICY and isinstance(kw.get("train_freq"), list):
        kw["train_freq"] = tuple(kw["train_freq"])
    kw.setdefault("policy", "MlpPolicy")
    return kw


def run_env_kwargs(cfg: dict) -> dict:
    """The env kwargs of a run (config.yaml) with its resolved observation source pinned, so
    that evaluation and resume use the observation the policy was trained on even if the
    task's default changes later."""
    kw = copy.deepcopy(cfg.get("env_kwargs") or {})
    src = (cfg.get("env_spec") or {}).get("observation_source")
    if src and "observation_source" not in kw:
        kw["observation_source"] = src
    return kw


# ---------------------------------------------------------------------------------------------
# trained agents


class RLAgent:
    """A trained SB3 policy acting on raw observations.

    Attributes: ``env_id``, ``algo`` ("ppo"/"sac"/"tqc"), ``kind`` (``algo``, or
    ``residual_<algo>`` for a residual agent), ``label`` (the kind, and the base controller of
    a residual agent), ``name`` (run folder name), ``model`` (the SB3 model), ``env_kwargs``
    (the run's env kwargs with its observation source pinned: build evaluation envs with
    these), ``obs_mean`` / ``obs_var`` (VecNormalize statistics, or None), ``clip_obs``,
    ``frame_stack`` (observations the policy sees at once, newest last, as SB3's
    VecFrameStack: zeros before an episode's first; the stack is predict's ``state``),
    ``residual`` (the run's residual entry, agents.residual, or None) and ``base`` (its base
    controller).
    """

    def __init__(self, model, env_id: str, algo: str, name: str, obs_rms=None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8, env_kwargs: dict | None = None,
                 frame_stack: int = 1, residual: dict | None = None, spec=None):
        self.model, self.env_id, self.algo, self.name = model, env_id, algo, name
        self.env_kwargs = dict(env_kwargs or {})
        self.obs_mean = None if obs_rms is None else np.asarray(obs_rms.mean, np.float64)
        self.obs_var = None if obs_rms is None else np.asarray(obs_rms.var, np.float64)
        self.clip_obs, self.epsilon = float(clip_obs), float(epsilon)
        self.frame_stack = int(frame_stack)
        self.obs_dim = int(model.observation_space.shape[0]) // self.frame_stack
        self.act_dim = int(model.action_space.shape[0])
        self.residual, self.base = residual, None
        self.kind, self.label = algo, algo
        if residual is not None:
            from .residual import build_base
            if spec is None:
                from cubesat_env.envs.sb3 import TASKS
                from cubesat_env.envs.spec import resolve
                spec = resolve(TASKS[env_id], **self.env_kwargs)
            self.base = build_base(residual, spec)
            self.kind = f"residual_{algo}"
            self.label = f"{self.kind} on {residual['base']} (scale {residual['scale']:g})"

    def _stacked(self, x: np.ndarray, state, episode_start) -> np.ndarray:
        """The frame stack (N, frame_stack * obs_dim) after adding the normalised x (N,
        obs_dim): lanes starting an episode (episode_start, or no state yet) start from
        zeros, as VecFrameStack does."""
        n, d = x.shape
        if state is None or np.shape(state) != (n, d * self.frame_stack):
            stack = np.zeros((n, d * self.frame_stack), np.float32)
        else:
            stack = np.array(state, np.float32)
            if episode_start is not None:
                stack[np.asarray(episode_start, bool).reshape(n)] = 0.0
        stack[:, :-d] = stack[:, d:]
        stack[:, -d:] = x
        return stack

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """VecNormalize's transform: clip((obs - mean) / sqrt(var + eps), +-clip_obs)."""
        obs = np.asarray(obs, dtype=np.float64)
        if self.obs_mean is not None:
            obs = np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon),
                          -self.clip_obs, self.clip_obs)
        return obs.astype(np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """obs: (obs_dim,) or (N, obs_dim) raw observations -> (action float32 of the same
        leading shape x act_dim, state)."""
        obs = np.asarray(obs)
        if obs.shape[-1:] != (self.obs_dim,) or obs.ndim not in (1, 2):
            raise ValueError(f"{self.name}: observation must have shape ({self.obs_dim},) or "
                             f"(N, {self.obs_dim}), got {obs.shape}")
        x = self.normalize_obs(obs)
        if self.frame_stack > 1:
            single = x.ndim == 1
            state = self._stacked(x.reshape(-1, self.obs_dim), state, episode_start)
            action, _ = self.model.predict(state[0] if single else state, None, None,
                                           deterministic)
        else:
            action, state = self.model.predict(x, state, episode_start, deterministic)
        if self.base is not None:
            from .residual import combine
            # episode_start reaches a stateful base (the mission's mode manager restarts there)
            base = self.base.predict(obs, episode_start=episode_start)[0]
            action = combine(base, action, self.residual["scale"])
        return np.asarray(action, dtype=np.float32), state

    def __repr__(self) -> str:
        return f"RLAgent({self.name!r}, env_id={self.env_id!r}, kind={self.label!r})"


def _vecnormalize_for(model_path: Path) -> Path | None:
    """vecnormalize.pkl beside model.zip; <ckpt>_vecnormalize.pkl beside a checkpoint."""
    cands = [model_path.with_name(model_path.stem + "_vecnormalize.pkl")]
    if model_path.name == "model.zip":
        cands.insert(0, model_path.with_name("vecnormalize.pkl"))
    return next((c for c in cands if c.exists()), None)


def load_agent(path: str | Path, device: str = "cpu") -> RLAgent:
    """Load a trained policy from a run folder (its model.zip) or a model/checkpoint .zip
    inside one (config.yaml of the run says the env id and algo).

    Unpickles the model and vecnormalize.pkl, which can run arbitrary code: load only models
    you trust."""
    path = Path(path)
    if path.is_dir():
        run_dir, model_path = path, path / "model.zip"
    else:
        model_path = path
        run_dir = path.parent.parent if path.parent.name == "checkpoints" else path.parent
    if not model_path.exists():
        raise FileNotFoundError(f"no model at {model_path}")
    cfg_path = run_dir / "config.yaml"
    if not cfg_path.exists():
        raise FileNotFoundError(f"{model_path}: no config.yaml in the run folder {run_dir}")
    cfg = yaml.safe_load(cfg_path.read_text())
    algo, env_id = cfg["algo"], cfg["env_id"]
    model = algo_class(algo).load(str(model_path), device=device)
    vn_path = _vecnormalize_for(model_path)
    obs_rms, clip_obs, eps = None, 10.0, 1e-8
    if vn_path is not None:
        with open(vn_path, "rb") as f:
            vn = pickle.load(f)
        if vn.norm_obs:
            obs_rms, clip_obs, eps = vn.obs_rms, vn.clip_obs, vn.epsilon
    return RLAgent(model, env_id, algo, run_dir.name, obs_rms, clip_obs, eps,
                   run_env_kwargs(cfg), int(cfg["hyperparams"].get("frame_stack", 1)),
                   cfg.get("residual"))
