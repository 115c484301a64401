"""``./rins test``: the whole test suite with pytest and the repository's pytest.ini."""
from __future__ import annotations

import argparse
import os
import pathlib
import sys

from rins_common.errors import UserError
from rins_common.options import RuntimeOptions


def repo_root(options: RuntimeOptions) -> pathlib.Path:
    """The repository root: $RINS_ROOT (set by ./rins), else found from this file."""
    if options.root is not None:
        return options.root
    for parent in pathlib.Path(__file__).resolve().parents:
        if (parent / "pytest.ini").is_file() and (parent / "src").is_dir():
            return parent
    raise UserError("cannot find the repository root (no pytest.ini above "
                    f"{pathlib.Path(__file__).resolve()}); set RINS_ROOT")


class _CountReport:
    """pytest plugin: one closing line with the number of tests, whatever the verbosity."""

    def __init__(self) -> None:
        self.line = ""

    def pytest_terminal_summary(self, terminalreporter, exitstatus, config):
        stats = terminalreporter.stats
        counts = {k: len(stats.get(k, []))
                  for k in ("passed", "failed", "error", "skipped", "xfailed", "xpassed")}
        ran = sum(counts[k] for k in ("passed", "failed", "xfailed", "xpassed"))
        detail = ", ".join(f"{n} {k}" for k, n in counts.items() if n)
        self.line = f"rins: {ran} tests ran ({detail or 'none'})"


def cmd_test(args: argparse.Namespace) -> int:
    import pytest  # only here: the other subcommands do not need it

    root = repo_root(args.options)
    ini = root / "pytest.ini"
    os.chdir(root)
    report = _CountReport()
    code = int(pytest.main(["-c", str(ini), "--rootdir", str(root), *args.extra],
                           plugins=[report]))
    if report.line:
        print(report.line, flush=True)
    if code == pytest.ExitCode.NO_TESTS_COLLECTED:
        print("rins: error: no tests were collected; that counts as a failure", file=sys.stderr)
    return code
