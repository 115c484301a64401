"""Search of rotation sequences for the least peak radial error of a deterministic error
set (ROS-free): what ``./rins optimize`` runs.

**Space.** A candidate is N stop-then-turn steps, each a 180 deg move of one gimbal joint
(outer or inner) in one sense, with one stop time and one turn time (constant rate
``180 / turn_s`` within the gimbal's rate limit) for all its steps. The cycle closes
when each joint turns by 0 net (as many +180 as -180 moves per joint), so N is even; the
IMU block is then at one of four attitudes (outer, inner joint each at 0 or 180 deg)
before every step, and the vehicle axis of each move follows from them
(:func:`rins_kinematics.schedule._axes_for_joint_moves`, the rule of yuan16-improved).

**Cost.** The ENU input of the error set over a step depends only on the attitude
before it and the move (the vehicle is static, the Earth rate constant in ENU), so the
inputs of 4 stops and 16 turns (:class:`Primitives`, from the IMU emulator's own model,
:class:`rins_analytic.inputs.NavErrorInputs`) assemble any candidate's cycle; the linear
model then runs the candidates as columns of the periodic modal algebra of
:mod:`rins_analytic.schemes`. The cost is the peak horizontal radial error over the
duration on the 1 s grid [m]; tested equal to the per-unit responses of the built-in
schedule for yuan16.

**Search.** Tasks (:class:`Visit`: :data:`ROUNDS` cost calls of :data:`BATCH` candidates
in one (N, stop, turn) cell) go round-robin over the cells; a task depends only on the
search seed, its place in that order and its cell's best before it (:func:`run_visit`),
so the tasks of different cells run in any order or in parallel (an :data:`Executor`:
:func:`run_serial` here, Dask in ``rins_tools.commands.optimize``) and the same seed and
candidate budget give the same best everywhere.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rins_common import earth
from rins_common.errors import UserError
from rins_imu_sim.config import ImuConfig
from rins_kinematics.schedule import (
    INNER,
    OUTER,
    Schedule,
    Step,
    _axes_for_joint_moves,
    _joint_moves,
)

from .dynamics import I_DLAT, I_DLON, LinearErrorModel
from .inputs import NavErrorInputs
from .schemes import MIN_BLOCK_STEPS, TERMS, _modal_periodic

#: Move codes: (joint, sense) of a 180 deg turn.
MOVES: tuple[tuple[int, int], ...] = ((OUTER, 1), (OUTER, -1), (INNER, 1), (INNER, -1))


def deterministic_set(imu: ImuConfig) -> ImuConfig:
    """The catalogue's terms of ``imu`` (:data:`rins_analytic.schemes.TERMS`) and nothing
    else (no random part, temperature or lever arm): the error set the search minimises."""
    gyro, accel = None, None
    for t in TERMS:
        v = t.value_of(imu)
        if v == 0.0:
            continue
        if t.sensor == "gyro":
            gyro = t.section_with(v, gyro)
        else:
            accel = t.section_with(v, accel)
    kw = {k: v for k, v in (("gyro", gyro), ("accel", accel)) if v is not None}
    return ImuConfig(rate_hz=imu.rate_hz, **kw)


def schedule_of(moves: NDArray, stop_s: float, turn_s: float, name: str = "optimized"
                ) -> Schedule:
    """The :class:`Schedule` of a candidate (move codes (N,), stop and turn time [s])."""
    jm = [(MOVES[int(c)][0], 180.0 * MOVES[int(c)][1]) for c in moves]
    steps = [Step(axis=a, angle_deg=g, rate_deg_s=180.0 / turn_s, stop_s=stop_s,
                  label=str(k + 1)) for k, (a, g) in enumerate(_axes_for_joint_moves(jm))]
    return Schedule.from_steps(name, steps, where=f"optimize candidate {name}")


def moves_of(schedule: Schedule) -> NDArray:
    """Move codes of a schedule made of 180 deg joint moves (e.g. yuan16)."""
    out = []
    for joint, ang in _joint_moves(schedule):
        if abs(abs(ang) - 180.0) > 1e-9:
            raise ValueError(f"{schedule.name}: a {ang} deg move is not in the search space")
        out.append(MOVES.index((joint, int(np.sign(ang)))))
    return np.array(out, dtype=np.int64)


class Primitives:
    """Mean ENU inputs (grid step h = 1 s) of one error set at each attitude and move.

    Attributes
    ----------
    stop : (4, 6) float
        Input at rest at attitude ``a = 2 outer + inner`` (joint at 180 deg = 1).
    turn : (4, 4, T, 6) float
        Input over each second of move ``c`` (:data:`MOVES`) from attitude ``a``.
    """

    def __init__(self, site, imu: ImuConfig, turn_s: int):
        rate = float(imu.rate_hz)
        self.m = int(round(rate))
        self.turn_s = int(turn_s)
        self.stop = np.zeros((4, 6))
        self.turn = np.zeros((4, 4, self.turn_s, 6))
        pad = 4                                                  # stop [s] before each step
        for a in range(4):
            pre = [c for c, on in ((0, a >> 1), (2, a & 1)) if on]
            for c in range(4):
                back = c ^ 1                                     # the opposite sense
                seq = pre + [c, back] + [p ^ 1 for p in reversed(pre)]
                sched = schedule_of(np.array(seq), pad, self.turn_s, "primitive")
                u = NavErrorInputs(sched, site, imu, self.m).steps(
                    0, (len(pre) + 1) * (pad + self.turn_s)) / 1.0
                k0 = len(pre) * (pad + self.turn_s)
                self.stop[a] = u[k0]
                self.turn[a, c] = u[k0 + pad:k0 + pad + self.turn_s]

    def cycles(self, moves: NDArray, stop_s: int) -> NDArray:
        """(P, 6, C) mean input over one cycle of each candidate (moves (C, N))."""
        C, N = moves.shape
        L = stop_s + self.turn_s
        u = np.empty((N * L, 6, C))
        att = np.zeros(C, dtype=np.int64)
        for k in range(N):
            c = moves[:, k]
            u[k * L:k * L + stop_s] = self.stop[att].T[None]
            u[k * L + stop_s:(k + 1) * L] = np.moveaxis(self.turn[att, c], 0, -1)
            att = att ^ np.where(c < 2, 2, 1)
        return u


@dataclass
class CostModel:
    """Peak radial error [m] of candidates over ``duration_s`` for one error set."""

    site: object
    imu: ImuConfig
    duration_s: float
    vertical: str = "hold"

    def __post_init__(self):
        model = LinearErrorModel(self.site, 1.0, self.vertical)
        self.prop = model.propagator(1.0)
        active = list(model.active)
        self.rows = np.array([active.index(I_DLAT), active.index(I_DLON)])
        rm, rn = (float(r) for r in earth.principal_radii(self.site.lat_rad, self.site.height_m))
        self.scale = np.array([rm, rn * math.cos(self.site.lat_rad)])
        self._prims: dict[int, Primitives] = {}
        self.evaluations = 0

    def primitives(self, turn_s: int) -> Primitives:
        if turn_s not in self._prims:
            self._prims[turn_s] = Primitives(self.site, self.imu, turn_s)
        return self._prims[turn_s]

    def peaks(self, moves: NDArray, stop_s: int, turn_s: int) -> NDArray:
        """(C,) peak radial error [m] of the candidates ``moves`` (C, N)."""
        u = self.primitives(turn_s).cycles(np.atleast_2d(moves), stop_s)
        P = u.shape[0]
        u = np.concatenate([u] * max(1, -(-MIN_BLOCK_STEPS // P)))
        n = int(math.floor(self.duration_s + 1e-9))
        peak = np.zeros(u.shape[-1])
        for _, y in _modal_periodic(self.prop, u, n, self.rows):
            r = np.hypot(y[:, 0] * self.scale[0], y[:, 1] * self.scale[1])
            peak = np.maximum(peak, r.max(axis=0))
        self.evaluations += u.shape[-1]
        return peak


def parse_steps(text: str | None, default: tuple[int, int] = (4, 16)) -> tuple[int, int]:
    """``N`` or ``LO-HI`` step counts; :class:`UserError` unless an even N >= 2 is in it
    (each joint must turn by 0 net to close the cycle, in 180 deg moves)."""
    if text is None:
        return default
    parts = str(text).split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) <= 2 else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or hi is None or lo > hi or lo < 1:
        raise UserError(f"--steps: {text!r} is not allowed; expected N or LO-HI, whole "
                        "numbers 1 <= LO <= HI (e.g. 16 or 8-16)")
    if not any(n % 2 == 0 and n >= 2 for n in range(lo, hi + 1)):
        raise UserError(f"--steps: {text!r} cannot close a cycle; allowed: a range holding an "
                        "even number >= 2 (each joint turns by 0 net in 180 deg moves)")
    return lo, hi


def random_closed(rng: np.random.Generator, n_cand: int, n_steps: int) -> NDArray:
    """(n_cand, n_steps) random closed candidates: per joint as many +180 as -180 moves."""
    out = np.empty((n_cand, n_steps), dtype=np.int64)
    for i in range(n_cand):
        n_outer = 2 * rng.integers(0, n_steps // 2 + 1)
        codes = ([0, 1] * (n_outer // 2)) + ([2, 3] * ((n_steps - n_outer) // 2))
        out[i] = rng.permutation(codes)
    return out


def mutate(rng: np.random.Generator, moves: NDArray, n_out: int) -> NDArray:
    """(n_out, N) neighbours of ``moves``: swap two steps, or move a (+, -) pair of one
    joint's moves to the other joint (both keep the cycle closed)."""
    out = np.repeat(moves[None], n_out, axis=0)
    for row in out:
        for _ in range(rng.integers(1, 3)):
            joint = 2 * rng.integers(0, 2)                 # 0: outer codes, 2: inner codes
            plus, minus = np.flatnonzero(row == joint), np.flatnonzero(row == joint + 1)
            if rng.random() < 0.25 and plus.size and minus.size:
                row[rng.choice(plus)] = joint ^ 2
                row[rng.choice(minus)] = (joint ^ 2) + 1
            else:
                i, j = rng.choice(len(row), 2, replace=False)
                row[i], row[j] = row[j], row[i]
    return out


@dataclass
class Best:
    """The best candidate found: moves (N,), stop and turn time [s], peak [m]."""

    moves: NDArray
    stop_s: int
    turn_s: int
    peak_m: float


#: Candidates per cost call (the columns of one modal run) and cost calls per task.
BATCH: int = 64
ROUNDS: int = 4
#: Probability that a round draws fresh random candidates instead of mutating the best.
RESTART_P: float = 0.3


@dataclass(frozen=True)
class Visit:
    """One task of the search: ``rounds`` cost calls of ``batch`` candidates in one
    (N, stop, turn) cell, each round mutating the cell's best so far (or restarting).

    Visit ``index`` k of a search over C cells is visit ``k // C`` of cell ``k % C``
    (round-robin); its random stream is ``SeedSequence(seed, spawn_key=(cell, visit))``,
    so what it draws depends on the search seed and its place alone, never on which
    process runs it or when.
    """

    index: int
    cell_index: int
    visit: int
    cell: tuple[int, int, int]          # (steps, stop_s, turn_s)
    seed: int
    batch: int = BATCH
    rounds: int = ROUNDS

    @property
    def candidates(self) -> int:
        return self.batch * self.rounds


def search_cells(steps: tuple[int, int], stops_s, turns_s) -> list[tuple[int, int, int]]:
    """The (N, stop [s], turn [s]) cells of the space: even N >= 2 in ``steps``, largest
    first (a 2N-step cycle holds every N-step one repeated twice, so the larger spaces are
    searched first), then stops, then turns."""
    return [(n, int(s), int(t)) for n in range(steps[1], steps[0] - 1, -1)
            if n % 2 == 0 and n >= 2 for s in stops_s for t in turns_s]


def plan_visits(cells: list[tuple[int, int, int]], seed: int, max_tasks: int | None = None,
                batch: int = BATCH, rounds: int = ROUNDS) -> Iterator[Visit]:
    """The search's tasks in order, round-robin over ``cells`` (endless without
    ``max_tasks``)."""
    k = 0
    while max_tasks is None or k < max_tasks:
        c = k % len(cells)
        yield Visit(k, c, k // len(cells), cells[c], int(seed), batch, rounds)
        k += 1


def run_visit(cost: CostModel, visit: Visit, parent: Best | None) -> Best:
    """The cell's best after ``visit`` given its best before (``parent``, None at first).

    The unit of work of the search (a Dask task with ``--workers``/``--scheduler``); a
    pure function of its arguments.
    """
    rng = np.random.default_rng(np.random.SeedSequence(
        visit.seed, spawn_key=(visit.cell_index, visit.visit)))
    n, s, t = visit.cell
    cur = parent
    for _ in range(visit.rounds):
        cand = (random_closed(rng, visit.batch, n) if cur is None or rng.random() < RESTART_P
                else mutate(rng, cur.moves, visit.batch))
        pk = cost.peaks(cand, s, t)
        i = int(np.argmin(pk))
        if cur is None or pk[i] < cur.peak_m:
            cur = Best(cand[i].copy(), s, t, float(pk[i]))
    return cur


#: ``executor(cost, visits, best_of, stop) -> tasks run``: runs the visits in order (each
#: after its cell's previous one), updates ``best_of`` (cell index -> Best) and stops
#: submitting when ``stop()`` is true (after at least one task).
Executor = Callable[[CostModel, Iterator[Visit], dict[int, Best], Callable[[], bool]], int]


def run_serial(cost: CostModel, visits: Iterator[Visit], best_of: dict[int, Best],
               stop: Callable[[], bool]) -> int:
    """The in-process :data:`Executor`."""
    done = 0
    for v in visits:
        if done and stop():
            break
        best_of[v.cell_index] = run_visit(cost, v, best_of.get(v.cell_index))
        done += 1
    return done


def search(cost: CostModel, steps: tuple[int, int], stops_s, turns_s, time_limit_s: float,
           seed: int = 0, batch: int = BATCH, start: list[Best] | None = None, *,
           candidates: int | None = None, rounds: int = ROUNDS,
           executor: Executor | None = None) -> tuple[Best, dict]:
    """Random restarts and local search in every (N, stop, turn) cell, round-robin.

    Parameters
    ----------
    cost : CostModel
    steps : (lo, hi)
        Step counts per cycle (even ones are searched).
    stops_s, turns_s : sequences of int
        Stop and turn times [s].
    time_limit_s : float
        Wall time [s] after which no new task starts (``math.inf``: none).
    seed : int
        Search seed (:class:`Visit`).
    start : list of Best
        Candidates known before (e.g. yuan16); each seeds its cell, and the result is
        never worse than the best of them.
    candidates : int, optional
        Budget: ``ceil(candidates / (batch * rounds))`` tasks. With it (and a time limit
        that does not stop the search first) the best depends on ``seed`` and the space
        only, not on the executor or the number of its workers.
    executor : Executor, optional
        Where the tasks run (default :func:`run_serial`).

    Returns
    -------
    best : Best
    stats : dict
        ``evaluations`` (candidates of the tasks run), ``tasks``, ``wall_s``,
        ``per_minute``, ``cells``, ``stopped_by`` ("candidates" or "time_limit").
    """
    t0 = time.perf_counter()
    cells = search_cells(steps, stops_s, turns_s)
    for t in sorted({c[2] for c in cells}):
        cost.primitives(t)                      # once, before the cost travels to workers
    best_of: dict[int, Best] = {}
    for b in start or []:
        key = (len(b.moves), b.stop_s, b.turn_s)
        if key in cells:
            best_of[cells.index(key)] = b
    per_task = batch * rounds
    max_tasks = None if candidates is None else max(1, -(-int(candidates) // per_task))
    done = (executor or run_serial)(
        cost, plan_visits(cells, seed, max_tasks, batch, rounds), best_of,
        lambda: time.perf_counter() - t0 >= time_limit_s)
    pool = list(start or []) + [best_of[i] for i in sorted(best_of)]
    best = min(pool, key=lambda b: b.peak_m)
    wall = time.perf_counter() - t0
    return best, {"evaluations": done * per_task, "tasks": done, "wall_s": wall,
                  "per_minute": 60.0 * done * per_task / max(wall, 1e-9), "cells": len(cells),
                  "candidates_per_task": per_task,
                  "stopped_by": "candidates" if done == max_tasks else "time_limit"}


__all__ = ["MOVES", "deterministic_set", "schedule_of", "moves_of", "Primitives", "CostModel",
           "parse_steps", "random_closed", "mutate", "Best", "BATCH", "ROUNDS", "Visit",
           "search_cells", "plan_visits", "run_visit", "Executor", "run_serial", "search"]
