"""Issue 16's bad-input rules for the design tools, end to end through the CLI: unknown
sequence or term names, a target without a unit, a search space that cannot close a
cycle, bad engine options: exit 2 with one line naming the option, the value and what is
allowed; no traceback, no output written. (Each command's own tests check the messages of
its library calls; this checks what a user sees.)"""
from __future__ import annotations

import pytest

from rins_tools import cli

CASES = [
    # (argv, the option or key named, the value, what is allowed)
    (["schemes", "--sequences", "yuan17"], "--sequences", "'yuan17'", "allowed: yuan16"),
    (["schemes", "--sequences", "single4,nope.yaml"], "turntable.sequence", "nope.yaml",
     "allowed: a built-in sequence"),
    (["schemes", "--terms", "gyro.bias.q"], "--terms", "'gyro.bias.q'", "allowed: gyro.bias.x"),
    (["budget", "--target", "1"], "--target", "'1'", "with a unit: m, km, nmi"),
    (["budget", "--target", "2 furlong"], "--target", "furlong", "m, km, nmi"),
    (["budget", "--target", "1nmi", "--set", "turntable.sequence=yuan17"],
     "turntable.sequence", "'yuan17'", "allowed: yuan16"),
    (["optimize", "--set", "turntable.sequence=yuan17"], "turntable.sequence", "'yuan17'",
     "allowed: yuan16"),
    (["optimize", "--steps", "7"], "--steps", "'7'", "cannot close a cycle; allowed: a range "
     "holding an even number >= 2"),
    (["optimize", "--steps", "3-3"], "--steps", "'3-3'", "cannot close a cycle"),
    (["optimize", "--steps", "0-1"], "--steps", "'0-1'", "expected N or LO-HI"),
    (["optimize", "--scheduler", "not an address"], "--scheduler", "'not an address'",
     "expected the address of a Dask scheduler"),
]


@pytest.mark.parametrize("argv, name, value, allowed", CASES,
                         ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_exits_2_naming_it(capsys, tmp_path, argv, name, value, allowed):
    out = tmp_path / "out"
    rc = cli.main([*argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert err.startswith("rins: error: ") and "\n" not in err and "Traceback" not in err
    for part in (name, value, allowed):
        assert part in err, (part, err)
    assert not out.exists()


@pytest.mark.parametrize("argv, value", [
    (["optimize", "--workers", "0"], "'0'"), (["optimize", "--workers", "x"], "'x'"),
    (["optimize", "--candidates", "-3"], "'-3'"), (["optimize", "--seed", "-1"], "'-1'")])
def test_bad_engine_numbers_are_refused_by_the_parser(capsys, argv, value):
    """argparse refuses them (exit 2) with the option, the value and what is expected."""
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert f"argument {argv[1]}: {value} is not allowed; expected an integer >= " in err
