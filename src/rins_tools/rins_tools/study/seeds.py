"""Seeds of the runs of a study: run ``i`` of ``--seed S`` draws from its own stream.

A run's ``imu.seed`` is a function of ``(S, i)`` alone, never of the order in which runs
were submitted, of which worker ran them or of whether a run was retried, so a study gives
the same numbers on any cluster. The derivation is numpy's own idiom for independent
streams: :class:`numpy.random.SeedSequence` with entropy ``S`` and spawn key ``(i,)``,
which is exactly the ``i``-th child of ``SeedSequence(S).spawn(n)`` for any ``n > i``.
Its first 64-bit output word, shifted right by one, gives the 63-bit ``imu.seed``
(the scenario key's range is ``0 .. 2**63 - 1``).
"""
from __future__ import annotations

import numpy as np

#: Largest ``imu.seed`` (the scenario key's upper bound).
SEED_MAX = 2**63 - 1


def run_seed(study_seed: int, run: int) -> int:
    """``imu.seed`` of run ``run`` (0-based) of a study seeded with ``study_seed``.

    Parameters
    ----------
    study_seed : int
        The study's ``--seed``, ``0 <= study_seed <= 2**63 - 1``.
    run : int
        Run index, ``>= 0``.

    Returns
    -------
    int
        A 63-bit seed, ``0 <= seed <= 2**63 - 1``.

    Examples
    --------
    >>> run_seed(1, 0) == run_seed(1, 0)
    True
    >>> run_seed(1, 0) != run_seed(1, 1) != run_seed(2, 0)
    True
    """
    if not 0 <= int(study_seed) <= SEED_MAX:
        raise ValueError(f"study seed must be in 0..2**63-1, got {study_seed}")
    if int(run) < 0:
        raise ValueError(f"run index must be >= 0, got {run}")
    seq = np.random.SeedSequence(entropy=int(study_seed), spawn_key=(int(run),))
    word = seq.generate_state(1, dtype=np.uint64)[0]
    return int(word >> np.uint64(1))


__all__ = ["SEED_MAX", "run_seed"]
