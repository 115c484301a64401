"""``./rins scenarios``: the built-in scenarios and rotation sequences, one line each."""
from __future__ import annotations

import argparse


def cmd_scenarios(args: argparse.Namespace) -> int:
    from rins_kinematics.schedule import BUILTIN

    from ..scenario import DEFAULT_SCENARIO, builtin_names

    names = builtin_names()
    width = max((len(n) for n in names), default=0)
    print("Built-in scenarios (--scenario NAME; * = the default of './rins run'):")
    for name, desc in names.items():
        mark = "*" if name == DEFAULT_SCENARIO else " "
        print(f" {mark} {name:<{width}}  {desc}")
    print("\nBuilt-in rotation sequences (turntable.sequence, or a schedule YAML file):")
    swidth = max((len(n) for n in BUILTIN), default=0)
    for name, desc in BUILTIN.items():
        print(f"   {name:<{swidth}}  {desc}")
    return 0
