"""Run a study: submit its runs, stream the results to ``--out``, summarise (ROS-free).

One function, :func:`run_study`, used by ``./rins montecarlo`` and ``./rins sweep``:

1. with ``--out`` open the study's directory (:class:`.store.StudyStore`; with
   ``--resume`` the finished runs are read back and not run again);
2. runs of a bad grid point fail at once with the point's reason;
3. the other runs, and one covariance task per grid point, go to the cluster
   (:func:`.engine.open_engine`) as futures, collected with ``as_completed``; each result
   is written as soon as it arrives, and the progress line advances;
4. the summary (:mod:`.stats`) and, with ``--out``, ``summary.json`` and the plots.

On Ctrl-C the cluster is stopped (the embedded one) or the pending tasks released (an
external one), and everything written so far stays readable; ``--resume`` continues.
"""
from __future__ import annotations

import json
import sys
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .definition import StudyDefinition, checkpoints_s, jsonable
from .engine import RETRIES, Engine, default_workers, normalize_address, open_engine
from .progress import RunProgress
from .seeds import run_seed
from .stats import point_summary, sweep_summary
from .store import StudyStore
from .task import RunResult, covariance_task, run_task


@dataclass
class Collected:
    """Everything a study has produced so far, keyed by ``(point, run)`` / point."""

    ok: dict[tuple[int, int], RunResult] = field(default_factory=dict)
    failed: dict[tuple[int, int], RunResult] = field(default_factory=dict)
    covariance: dict[int, dict[str, Any]] = field(default_factory=dict)

    def add(self, result: RunResult) -> None:
        key = (result.point, result.run)
        (self.ok if result.ok else self.failed)[key] = result
        (self.failed if result.ok else self.ok).pop(key, None)


@dataclass
class StudyOutcome:
    """What :func:`run_study` returns."""

    summary: dict[str, Any]
    collected: Collected
    out: Path | None = None
    plots: list[Path] = field(default_factory=list)


class _Writer:
    """Writes each result as it arrives (when there is an output directory)."""

    def __init__(self, definition: StudyDefinition, store: StudyStore | None):
        self.store = store
        self.sets = {p.index: json.dumps(jsonable(p.set_values)) for p in definition.points}
        self.cps = {p.index: checkpoints_s(p.duration_s) for p in definition.points
                    if p.duration_s is not None}

    def run(self, result: RunResult) -> None:
        if self.store is not None:
            self.store.write_run(result, self.sets[result.point], self.cps.get(result.point, []))

    def covariance(self, cov: dict[str, Any]) -> None:
        if self.store is not None and cov.get("ok"):
            self.store.write_covariance(cov)


def _lost(meta: tuple, exc: BaseException | None) -> RunResult:
    """A run whose task itself failed (e.g. a worker lost more often than allowed)."""
    point, run, seed = meta
    reason = "task lost" if exc is None else f"{type(exc).__name__}: {exc}"
    return RunResult(point, run, seed, False, reason)


def _submit(engine: Engine, definition: StudyDefinition, pending_points: list[int],
            skip: set[tuple[int, int]]) -> dict[Any, tuple]:
    """Submit the covariance tasks, then the runs not in ``skip``; future -> what it is."""
    client, token = engine.client, uuid.uuid4().hex[:8]
    futures: dict[Any, tuple] = {}
    for p in definition.points:
        if p.index in pending_points:
            t_ns = next(definition.run_specs(p)).series_t_ns
            fut = client.submit(covariance_task, p.index, p.scenario.name, p.values, t_ns,
                                key=f"rins-cov-p{p.index:04d}-{token}", retries=RETRIES)
            futures[fut] = ("cov", p.index)
    for p in definition.points:
        if p.scenario is None:
            continue
        for spec in definition.run_specs(p):
            if (spec.point, spec.run) in skip:
                continue
            fut = client.submit(run_task, spec, key=f"rins-run-p{spec.point:04d}-r{spec.run:06d}"
                                f"-{token}", retries=RETRIES)
            futures[fut] = ("run", (spec.point, spec.run, spec.seed))
    return futures


def _collect(engine: Engine, futures: dict[Any, tuple], collected: Collected, writer: _Writer,
             progress: RunProgress) -> None:
    """Take each result as it completes: write it, count it, report a failure."""
    from distributed import as_completed

    try:
        for fut in as_completed(list(futures), loop=engine.client.loop):
            kind, meta = futures.pop(fut)
            try:
                value = fut.result()
            except Exception as exc:  # the task (not the run) failed: lost worker, cancelled
                value = None if kind == "cov" else _lost(meta, exc)
            fut.release()
            if kind == "cov":
                cov = value or {"point": meta, "ok": False, "error": "covariance task lost"}
                collected.covariance[meta] = cov
                writer.covariance(cov)
                continue
            collected.add(value)
            writer.run(value)
            progress.update(1, 0 if value.ok else 1)
            if not value.ok:
                progress.message(f"rins: run {value.run} (point {value.point}, seed {value.seed}) "
                                 f"failed: {value.error}")
    finally:
        if futures:     # interrupted: release what is still pending or running
            engine.client.cancel(list(futures))


def _bad_points(definition: StudyDefinition, collected: Collected, writer: _Writer) -> None:
    """The runs of every invalid grid point fail at once with the point's reason."""
    for p in definition.points:
        if p.scenario is not None:
            continue
        for i in range(definition.runs):
            result = RunResult(p.index, i, run_seed(definition.seed, i), False, p.error or "")
            collected.add(result)
            writer.run(result)


def _pending(definition: StudyDefinition, collected: Collected
             ) -> tuple[list[int], set[tuple[int, int]], int]:
    """Points still without a covariance, the runs to skip, and the count of runs to do."""
    need_cov = [p.index for p in definition.points
                if p.scenario is not None and p.index not in collected.covariance]
    skip = set(collected.ok)
    todo = sum(1 for p in definition.points if p.scenario is not None
               for i in range(definition.runs) if (p.index, i) not in skip)
    return need_cov, skip, todo


@contextmanager
def _maybe_engine(needed: bool, workers: int | None, scheduler: str | None
                  ) -> Iterator[Engine | None]:
    """A cluster when there is work for one, else None."""
    if not needed:
        yield None
        return
    with open_engine(workers, scheduler) as engine:
        yield engine


def _engine_label(workers: int | None, scheduler: str | None) -> dict[str, Any]:
    if scheduler:
        return {"scheduler": normalize_address(scheduler), "workers": None}
    return {"scheduler": "local", "workers": default_workers() if workers is None else workers}


def run_study(definition: StudyDefinition, *, workers: int | None = None,
              scheduler: str | None = None, out: str | Path | None = None,
              resume: bool = False, stream: TextIO | None = None) -> StudyOutcome:
    """Run (or continue) a study; return its summary and results.

    Parameters
    ----------
    definition : StudyDefinition
        The validated study.
    workers, scheduler
        As :func:`.engine.open_engine`.
    out : path, optional
        ``--out DIR``: results stream there, then ``summary.json`` and the plots.
    resume : bool
        Continue the study in ``out`` (needs ``out``).
    stream : text stream, optional
        Progress and failure messages (default stderr).
    """
    wall0 = time.perf_counter()
    engine_info = _engine_label(workers, scheduler)          # a bad address: before anything
    store = StudyStore(out, definition.identity(), resume) if out is not None else None
    collected = Collected()
    if store is not None and resume:
        collected.ok.update(store.finished_runs())
        collected.covariance.update(store.covariances())
    writer = _Writer(definition, store)
    total = definition.runs * len(definition.points)
    progress = RunProgress(f"{definition.mode} {definition.scenario_name}", total,
                           done=len(collected.ok), stream=stream or sys.stderr)
    need_cov, skip, todo = _pending(definition, collected)
    try:
        with _maybe_engine(bool(todo or need_cov), workers, scheduler) as engine:
            if store is not None:
                store.create()
            _bad_points(definition, collected, writer)
            progress.update(len(collected.failed), len(collected.failed), force=True)
            if engine is not None:
                engine_info = engine.describe()
                progress.start()
                _collect(engine, _submit(engine, definition, need_cov, skip), collected,
                         writer, progress)
    except KeyboardInterrupt:
        progress.finish()
        where = f" in {str(out)!r}; continue with --resume" if out is not None else ""
        progress.message(f"rins: interrupted: {len(collected.ok)} of {total} runs finished{where}")
        raise
    progress.finish()
    summary = summarize_study(definition, collected, engine_info, time.perf_counter() - wall0)
    outcome = StudyOutcome(summary, collected, Path(out) if out is not None else None)
    if store is not None:
        from rins_tools.summary import write_json
        write_json(summary, store.root / "summary.json")
        outcome.plots = write_plots(definition, collected, summary, store.root)
    return outcome


def summarize_study(definition: StudyDefinition, collected: Collected,
                    engine: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The montecarlo summary (one point) or the sweep summary (``points``)."""
    points = []
    for p in definition.points:
        ok = [r for (pi, _), r in collected.ok.items() if pi == p.index and r.run < definition.runs]
        failed = [r for (pi, _), r in collected.failed.items()
                  if pi == p.index and r.run < definition.runs]
        run_wall = float(sum(r.wall_s for r in ok))
        s = point_summary(definition, p, ok, failed, collected.covariance.get(p.index), engine,
                          wall_s if definition.mode == "montecarlo" else run_wall)
        points.append(s if definition.mode == "montecarlo"
                      else {"set": jsonable(p.set_values), **s})
    if definition.mode == "montecarlo":
        return points[0]
    return sweep_summary(definition, points, engine, wall_s)


def radial_matrix(definition: StudyDefinition, collected: Collected, point: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(t_s (T,), radial_m (R, T))`` of the successful runs of a point, in run order."""
    runs = sorted((r for (pi, _), r in collected.ok.items()
                   if pi == point and r.run < definition.runs), key=lambda r: r.run)
    if not runs:
        return np.zeros(0), np.zeros((0, 0))
    return runs[0].series["t_s"], np.stack([r.series["radial_error_m"] for r in runs])


def write_plots(definition: StudyDefinition, collected: Collected, summary: dict[str, Any],
                out: Path) -> list[Path]:
    """The study's plots (see :mod:`.plots`) in ``out``."""
    from . import plots

    paths: list[Path] = []
    title = f"{definition.mode} {definition.scenario_name}"
    if definition.mode == "sweep":
        varies = [(v.key, [jsonable(x) for x in v.values]) for v in definition.varies]
        return plots.sweep_figures(varies, summary["points"], title, out)
    t_s, radial = radial_matrix(definition, collected, 0)
    if radial.shape[0] == 0:
        return paths
    cov = collected.covariance.get(0)
    drms = None
    if cov is not None and cov.get("ok"):
        from .stats import at_times
        drms = np.hypot(at_times(cov["t_s"], cov["sigma_north_m"], t_s),
                        at_times(cov["t_s"], cov["sigma_east_m"], t_s))
    paths.append(plots.bands_figure(t_s, radial, drms, title, out / "radial-bands.png"))
    paths.append(plots.histogram_figure(radial[:, -1], title, out / "final-radial-histogram.png"))
    return paths


__all__ = ["run_study", "summarize_study", "StudyOutcome", "Collected", "write_plots",
           "radial_matrix"]
