"""What a study is: its grid points, runs, seeds and sample times (ROS-free).

A study is a base scenario (``--scenario``, ``--set``, ``--duration``), an optional grid
of ``--vary KEY=V1,V2,...`` values (a sweep; a Monte Carlo study is the grid of one
point), ``--runs N`` per point and ``--seed S``. Run ``i`` of every point uses
``imu.seed = run_seed(S, i)`` (:mod:`.seeds`): the same N draws at every grid point
(common random numbers), so differences between points are not sampling noise.

Each point's scenario is validated here, before anything runs: an unknown ``--vary``
key is bad input (:class:`UserError`, exit 2), an invalid value makes that point *bad*
(its runs fail with the validation message; the other points go on).

:meth:`StudyDefinition.identity` is what ``--resume`` compares: everything that decides
the numbers of a run (the resolved scenario of every point, the seed, the sample times),
and not ``--runs`` (run ``i`` does not depend on N, so a study can be extended).
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from rins_common.errors import UserError
from rins_common.units import DAY, HOUR, NS

from ..scenario import Scenario, load_scenario, parse_set
from .seeds import SEED_MAX, run_seed

#: Version of the output layout and of the sample times; a study written by another
#: version is never resumed.
FORMAT_VERSION = 1

#: Candidate checkpoints [s]: those within the duration, plus the end, are reported.
CHECKPOINT_GRID_S: tuple[float, ...] = (1 * HOUR, 6 * HOUR, 24 * HOUR, 72 * HOUR, 7 * DAY,
                                        14 * DAY, 30 * DAY, 90 * DAY, 365 * DAY)

#: Points of each run's error series (plus the checkpoints).
SERIES_POINTS = 200

#: The key a study sets itself, per run.
SEED_KEY = "imu.seed"


def checkpoints_s(duration_s: float) -> list[float]:
    """The checkpoints of a run of ``duration_s`` seconds: 1 h, 6 h, 24 h, 72 h, 7 d, ...
    that fall strictly within the duration, then the end."""
    return [c for c in CHECKPOINT_GRID_S if c < duration_s] + [float(duration_s)]


def series_times_s(duration_s: float) -> list[float]:
    """Sample times [s] of each run's error series: a step of about ``duration /
    SERIES_POINTS`` in whole seconds (on the INS's and the covariance's 1 s grid),
    the checkpoints and the end, sorted."""
    step_s = max(1, round(duration_s / SERIES_POINTS))
    grid = [float(step_s * k) for k in range(1, int(duration_s // step_s) + 1)]
    return sorted(set(grid) | set(checkpoints_s(duration_s)))


def split_top_level(text: str) -> list[str]:
    """Split ``text`` at commas outside brackets, braces and quotes.

    >>> split_top_level("1,[0.01,0,0],{xy: 1, xz: 2},'a,b'")
    ['1', '[0.01,0,0]', '{xy: 1, xz: 2}', "'a,b'"]
    """
    parts: list[str] = []
    depth, quote, start = 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


@dataclass(frozen=True)
class Vary:
    """One ``--vary KEY=V1,V2,...``: the key, each value's YAML text and its value."""

    key: str
    texts: tuple[str, ...]
    values: tuple[Any, ...]


def parse_vary(item: str) -> Vary:
    """``KEY=V1,V2,...`` -> :class:`Vary`; the key must be a scenario key (else
    :class:`UserError`), every value valid YAML."""
    if "=" not in item:
        raise UserError(f"--vary: {item!r} is not allowed; expected KEY=V1,V2,... "
                        "(e.g. turntable.stop_s=10,30,60 or imu.gyro.bias_deg_h=[0,0,0],[0.01,0,0])")
    key, text = (s.strip() for s in item.split("=", 1))
    if key == SEED_KEY:
        raise UserError(f"--vary {SEED_KEY}: not allowed; each run's seed is derived from "
                        "--seed and the run index (use --seed)")
    texts = split_top_level(text)
    if any(t == "" for t in texts):
        raise UserError(f"--vary {key}: {text!r} has an empty value; expected V1,V2,... "
                        "(a list value in brackets: [0.01,0,0])")
    values = tuple(parse_set(f"{key}={t}")[1] for t in texts)   # checks the key exists
    return Vary(key, tuple(texts), values)


def parse_varies(items: Sequence[str]) -> list[Vary]:
    """Every ``--vary``; a key given twice is bad input."""
    varies = [parse_vary(it) for it in items]
    keys = [v.key for v in varies]
    for k in keys:
        if keys.count(k) > 1:
            raise UserError(f"--vary {k}: given more than once; put all its values in one "
                            "--vary KEY=V1,V2,...")
    return varies


def expand_grid(varies: Sequence[Vary]) -> list[list[tuple[str, str, Any]]]:
    """The grid of the varied keys, first key slowest: one list of ``(key, text, value)``
    per point (one empty point without ``--vary``)."""
    axes = [[(v.key, t, x) for t, x in zip(v.texts, v.values)] for v in varies]
    return [list(combo) for combo in itertools.product(*axes)]


def resolved_values(scenario: Scenario) -> dict[str, Any]:
    """The scenario's resolved keys as plain YAML data (what a worker rebuilds the
    scenario from, and what resume compares), without ``name`` and ``imu.seed``."""
    data = yaml.safe_load(scenario.to_yaml())
    data.pop("name", None)
    data["imu"].pop("seed", None)
    return data


@dataclass(frozen=True)
class Point:
    """One grid point: its ``--vary`` values and its scenario (None when invalid, with
    the reason in ``error``)."""

    index: int
    set_values: dict[str, Any]
    scenario: Scenario | None
    error: str | None = None

    @property
    def values(self) -> dict[str, Any] | None:
        return None if self.scenario is None else resolved_values(self.scenario)

    @property
    def duration_s(self) -> float | None:
        return None if self.scenario is None else self.scenario.duration_s


@dataclass(frozen=True)
class RunSpec:
    """What one task needs: the point's resolved scenario and the run's seed."""

    point: int
    run: int
    seed: int
    name: str
    values: dict[str, Any]
    series_t_ns: tuple[int, ...]


@dataclass(frozen=True)
class StudyDefinition:
    """A validated study (see the module docstring)."""

    mode: str
    scenario_name: str
    seed: int
    runs: int
    duration_s: float
    varies: tuple[Vary, ...]
    points: tuple[Point, ...]

    def identity(self) -> dict[str, Any]:
        """What ``--resume`` requires to be equal (JSON data)."""
        return {"format": FORMAT_VERSION, "mode": self.mode, "scenario": self.scenario_name,
                "seed": self.seed,
                "vary": [[v.key, [jsonable(x) for x in v.values]] for v in self.varies],
                "points": [{"set": {k: jsonable(x) for k, x in p.set_values.items()},
                            "scenario": p.values, "error": p.error} for p in self.points]}

    def run_specs(self, point: Point) -> Iterator[RunSpec]:
        """The ``--runs`` tasks of a valid point, in run order."""
        assert point.scenario is not None
        values = point.values
        t_ns = tuple(int(round(t * NS)) for t in series_times_s(point.scenario.duration_s))
        for i in range(self.runs):
            yield RunSpec(point.index, i, run_seed(self.seed, i), point.scenario.name,
                          values, t_ns)


def jsonable(x: Any) -> Any:
    """A YAML value as JSON data (anything exotic, e.g. a date, as its text)."""
    if x is None or isinstance(x, (bool, int, str)):
        return x
    if isinstance(x, float):
        return x if math.isfinite(x) else str(x)
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, np.generic):
        return jsonable(x.item())
    return str(x)


def check_seed(seed: int | None) -> None:
    if seed is not None and not 0 <= seed <= SEED_MAX:
        raise UserError(f"--seed: {seed} is not allowed; expected an integer in 0..2**63-1")


def build_definition(mode: str, scenario: str | None, overrides: Sequence[str],
                     duration: str | None, vary_items: Sequence[str], runs: int,
                     seed: int | None) -> StudyDefinition:
    """Validate a study from the command line's values.

    Parameters
    ----------
    mode : {"montecarlo", "sweep"}
    scenario, overrides, duration
        The scenario options (``--scenario``, ``--set`` items, ``--duration`` text).
    vary_items : sequence of str
        The ``--vary`` items (empty for a Monte Carlo study).
    runs : int
        Runs per point, ``>= 1``.
    seed : int or None
        ``--seed``; default the scenario's ``imu.seed``.

    Raises
    ------
    UserError
        Bad input (base scenario, ``--vary`` syntax or key, ``--runs``, ``--seed``).
    """
    if runs < 1:
        raise UserError(f"--runs: {runs} is not allowed; expected an integer >= 1")
    check_seed(seed)
    base = load_scenario(scenario, overrides, duration)
    varies = parse_varies(vary_items)
    if duration is not None and any(v.key == "duration_s" for v in varies):
        raise UserError("--vary duration_s: not allowed together with --duration; use one")
    points = []
    for index, combo in enumerate(expand_grid(varies)):
        sets = list(overrides) + [f"{key}={text}" for key, text, _ in combo]
        set_values = {key: value for key, _, value in combo}
        try:
            points.append(Point(index, set_values, load_scenario(scenario, sets, duration)))
        except UserError as exc:      # a bad point: its runs fail, the others go on
            points.append(Point(index, set_values, None, str(exc)))
    study_seed = int(base.imu.seed if seed is None else seed)
    return StudyDefinition(mode, base.name, study_seed, int(runs), base.duration_s,
                           tuple(varies), tuple(points))


__all__ = ["FORMAT_VERSION", "CHECKPOINT_GRID_S", "SERIES_POINTS", "checkpoints_s",
           "series_times_s", "split_top_level", "Vary", "parse_vary", "parse_varies",
           "expand_grid", "resolved_values", "Point", "RunSpec", "StudyDefinition",
           "jsonable", "build_definition"]
