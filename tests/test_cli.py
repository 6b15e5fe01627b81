"""agents._cli.run_cli: the exit statuses of the train, sweep and rllib commands."""

import pytest

from agents import _cli
from cubesat_env.config import ConfigError


def _raises(exc):
    def main(argv):
        raise exc
    return main


def test_exit_statuses(capsys):
    seen = []
    assert _cli.run_cli(seen.append, ["--x"]) == 0 and seen == [["--x"]]
    assert _cli.run_cli(_raises(KeyboardInterrupt())) == 130
    assert _cli.run_cli(_raises(ConfigError("a.yaml: lr: must be > 0"))) == 1
    assert capsys.readouterr().err == "error: a.yaml: lr: must be > 0\n"
    with pytest.raises(ValueError):  # anything else is a bug: its traceback stays
        _cli.run_cli(_raises(ValueError("boom")))


@pytest.mark.parametrize("module", ["agents.train", "agents.sweep", "agents.rllib"])
def test_every_command_uses_it(module, monkeypatch):
    import importlib

    try:
        mod = importlib.import_module(module)
    except ImportError as e:  # the train / ray extras
        pytest.skip(str(e))
    monkeypatch.setattr(mod, "main", _raises(ConfigError("x")))
    assert mod.cli([]) == 1
