"""The start of a rins process that is not a node of ``run_node`` (the recorder, the
Foxglove bridge): its command line, the environment read once, and a stop flag the
SIGINT/SIGTERM handlers set, so its main loop can drain and close before it exits."""
from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rins_common.errors import UserError
from rins_common.options import RuntimeOptions, from_environ


@dataclass
class ProcessStart:
    """What :func:`start` gives a process's ``main``.

    Attributes
    ----------
    argv : list of str
        The whole command line, ROS arguments included (for ``rclpy.init``).
    opts : argparse.Namespace
        The process's own options (ROS arguments removed).
    options : RuntimeOptions
        The environment's settings.
    stop : dict
        ``{"signal": 0}``; the signal number once SIGINT or SIGTERM arrived.
    """

    argv: list[str]
    opts: argparse.Namespace
    options: RuntimeOptions
    stop: dict[str, int] = field(default_factory=lambda: {"signal": 0})


def start(prog: str, parse: Callable[[Sequence[str]], argparse.Namespace],
          args: Sequence[str] | None) -> ProcessStart | None:
    """Parse the command line and the environment, install the stop handlers; None (after
    one line on stderr naming the setting) when the environment is bad."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if args is None else args)
    opts = parse(remove_ros_args(argv)[1:])
    try:
        options = from_environ(os.environ)
    except UserError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return None
    ps = ProcessStart(argv, opts, options)

    def on_signal(signum: int, _frame: Any) -> None:
        ps.stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return ps


__all__ = ["ProcessStart", "start"]
