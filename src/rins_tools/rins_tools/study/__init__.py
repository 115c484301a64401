"""Monte Carlo studies and parameter sweeps of the batch engine on Dask (ROS-free).

``./rins montecarlo`` and ``./rins sweep`` are thin commands over this package:

* :mod:`.definition`: the study (grid points of ``--vary``, ``--runs``, ``--seed``,
  checkpoints and sample times), validated before anything runs;
* :mod:`.seeds`: run ``i``'s ``imu.seed`` from ``--seed`` and ``i`` alone;
* :mod:`.task`: one run = one task, :func:`rins_tools.batch.simulate` and nothing else;
  the INS's own covariance once per grid point;
* :mod:`.engine`: an embedded ``distributed.LocalCluster`` or ``Client(ADDRESS)``;
* :mod:`.store`: results streamed to ``--out DIR`` as Parquet, one file per run, atomic;
  ``--resume``;
* :mod:`.stats`: the contract's summary JSON; :mod:`.plots`: bands, histogram, sweep;
* :mod:`.runner`: :func:`run_study`, which ties them together.

Example
-------
>>> from rins_tools.study import build_definition, run_study
>>> d = build_definition("montecarlo", "navgrade", [], "2h", [], runs=20, seed=1)
>>> summary = run_study(d, workers=2, out="mc-navgrade").summary
"""
from __future__ import annotations

from .definition import StudyDefinition, build_definition, checkpoints_s, parse_vary
from .engine import StudyError
from .runner import StudyOutcome, run_study
from .seeds import run_seed

__all__ = ["StudyDefinition", "StudyError", "StudyOutcome", "build_definition", "checkpoints_s",
           "parse_vary", "run_seed", "run_study"]
