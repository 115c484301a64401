"""The ./rins command line: every subcommand parses its contract options, has --help,
dispatches lazily, and maps UserError to exit status 2."""
from __future__ import annotations

import importlib.machinery
import sys
import types

import pytest

from rins_common.errors import UserError
from rins_tools import cli

SUBCOMMANDS = ("run", "batch", "replay", "analyze", "report", "scenarios", "test")


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    assert f"usage: rins {command}" in capsys.readouterr().out


def test_contract_options_parse():
    parser = cli.build_parser()
    args = parser.parse_args(["run", "--scenario", "paper-fig3", "--duration", "2h",
                              "--set", "imu.gyro.bias_deg_h=[0.01,0,0]", "--set", "imu.seed=3",
                              "--speed", "max", "--bag", "bags/x", "--no-record",
                              "--json", "s.json"])
    assert (args.scenario, args.duration, args.speed, args.bag, args.no_record, args.json) == (
        "paper-fig3", "2h", "max", "bags/x", True, "s.json")
    assert args.overrides == ["imu.gyro.bias_deg_h=[0.01,0,0]", "imu.seed=3"]

    args = parser.parse_args(["batch", "--json", "b.json", "--out", "out", "--duration", "14d"])
    assert (args.json, args.out, args.duration, args.overrides) == ("b.json", "out", "14d", [])

    args = parser.parse_args(["replay", "bags/run1", "--speed", "2", "--set", "ins.x=1",
                              "--bag", "bags/replay1", "--json", "r.json"])
    assert (args.bag, args.speed, args.overrides, args.out_bag, args.json) == (
        "bags/run1", "2", ["ins.x=1"], "bags/replay1", "r.json")

    args = parser.parse_args(["analyze", "--scenario", "x.yaml", "--out", "plots"])
    assert (args.scenario, args.out) == ("x.yaml", "plots")

    args = parser.parse_args(["report", "bags/run1", "--out", "plots"])
    assert (args.bag, args.out) == ("bags/run1", "plots")


def test_unknown_option_is_bad_input(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "--no-such-option"])
    assert exc.value.code == 2
    assert "rins run: error: unrecognized arguments: --no-such-option" in capsys.readouterr().err


def _fake_command(monkeypatch, name, func):
    module_name = f"rins_tools.commands.{name}"
    module = types.ModuleType(module_name)
    module.__spec__ = importlib.machinery.ModuleSpec(module_name, loader=None)
    setattr(module, f"cmd_{name}", func)
    monkeypatch.setitem(sys.modules, module_name, module)


@pytest.mark.parametrize("argv, message", [
    (["run", "--duration", "-5s"], "--duration: '-5s' is not a duration"),
    (["run", "--speed", "-2"], "--speed: '-2' is not allowed"),
])
def test_a_negative_value_reaches_the_option_check(argv, message, capsys):
    # with a space argparse would take "-5s" for an option ("expected one argument")
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rins: error: {message}") and err.count("\n") == 1


def test_dispatch_returns_the_command_status(monkeypatch):
    seen = {}

    def cmd_batch(args):
        seen["args"] = args
        return 0

    _fake_command(monkeypatch, "batch", cmd_batch)
    assert cli.main(["batch", "--scenario", "ideal"]) == 0
    assert seen["args"].scenario == "ideal"


def test_user_error_exits_2_with_one_line(monkeypatch, capsys):
    def cmd_batch(args):
        raise UserError("imu.rate_hz: -1 is not allowed; allowed: > 0")

    _fake_command(monkeypatch, "batch", cmd_batch)
    assert cli.main(["batch"]) == 2
    assert capsys.readouterr().err == "rins: error: imu.rate_hz: -1 is not allowed; allowed: > 0\n"


def test_other_exceptions_propagate(monkeypatch):
    def cmd_batch(args):
        raise RuntimeError("boom")

    _fake_command(monkeypatch, "batch", cmd_batch)
    with pytest.raises(RuntimeError, match="boom"):
        cli.main(["batch"])


def test_missing_command_module_is_not_implemented(monkeypatch, capsys):
    monkeypatch.setattr(cli.importlib.util, "find_spec", lambda name: None)
    assert cli.main(["analyze"]) == 1
    assert capsys.readouterr().err == "rins: 'analyze' is not implemented yet\n"


def test_test_command_passes_unknown_options_on(monkeypatch):
    seen = {}

    def cmd_test(args):
        seen["extra"] = args.extra
        return 0

    _fake_command(monkeypatch, "test", cmd_test)
    assert cli.main(["test", "-k", "schedule", "-x"]) == 0
    assert seen["extra"] == ["-k", "schedule", "-x"]
