"""A plugin adds a command to ``empc`` the way it adds a domain (``empc_register_commands``)."""

from __future__ import annotations

import types

import pytest

import empc_core.plugins as plugins
from empc_core.cli import build_parser, main
from empc_core.errors import ConfigError
from empc_core.hookspecs import hookimpl
from empc_core.plugins import Registry, _load


class _EntryPoint:
    def __init__(self, name, target):
        self.name, self.value, self.dist, self._target = name, f"{name}.plugin", None, target

    def load(self):
        return self._target


def _greet(parser):
    """say hello a number of times"""
    parser.add_argument("who")
    parser.add_argument("--times", type=int, default=1)

    def run(args):
        if args.who == "nobody":
            raise ConfigError("greet: nobody to greet (give a name)")
        print(" ".join([f"hello {args.who}"] * args.times))
        return 0

    return run


def _broken(parser):
    raise ValueError("no arguments today")


def _plugin():
    module = types.ModuleType("greeter")

    @hookimpl
    def empc_register_commands(register):
        register("greet", _greet)
        register("run", _greet)       # empc's own name: left out
        register("broken", _broken)   # raises when added: left out

    module.empc_register_commands = empc_register_commands
    return module


@pytest.fixture
def registry(monkeypatch):
    reg = Registry()
    _load(reg, [_EntryPoint("greeter", _plugin())])
    monkeypatch.setattr(plugins, "_REGISTRY", reg)
    return reg


def test_a_plugins_command_runs_with_its_own_arguments(registry, capsys):
    assert registry.names("command") == ["broken", "greet", "run"]
    assert registry.plugins["greeter"].registers["command"] == ["greet", "run", "broken"]
    assert main(["greet", "Ada", "--times", "2"]) == 0
    assert capsys.readouterr().out == "hello Ada hello Ada\n"


def test_its_errors_are_printed_like_empcs_own(registry, capsys):
    assert main(["greet", "nobody"]) == 2
    assert capsys.readouterr().err.endswith("error: greet: nobody to greet (give a name)\n")


def test_it_is_listed_in_the_help_and_bad_ones_are_left_out_naming_the_plugin(registry, capsys):
    parser = build_parser()
    err = capsys.readouterr().err
    assert "note: plugin 'greeter' registers the command 'run', which is empc's own: left out" in err
    assert "note: plugin 'greeter': command 'broken' left out: ValueError: no arguments today" in err
    text = parser.format_help()
    assert "greet" in text and "say hello a number of times" in text and "broken" not in text
    assert parser.parse_args(["run", "configs/feeding.yaml"]).func.__name__ == "_cmd_run"  # empc's own run
    with pytest.raises(SystemExit):
        parser.parse_args(["broken"])


def test_without_plugin_commands_the_parser_is_empcs_own(monkeypatch):
    reg = Registry()
    _load(reg, [])
    monkeypatch.setattr(plugins, "_REGISTRY", reg)
    assert reg.names("command") == []
    assert "greet" not in build_parser().format_help()
