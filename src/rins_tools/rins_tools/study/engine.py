"""Where a study's runs execute: an embedded local Dask cluster or an existing one.

Without ``--scheduler`` the study starts a :class:`distributed.LocalCluster` of
``--workers K`` worker *processes* with one thread each (the batch engine is one
sequential, compiled loop per run; processes sidestep the GIL), and stops it at the end,
on an error or on Ctrl-C. With ``--scheduler ADDRESS`` it connects a
:class:`distributed.Client` to a scheduler a user started (``dask scheduler``, with
``dask worker ADDRESS`` processes on any machines) and leaves that cluster running.

Every run is one task (:func:`.task.run_task`), submitted with :data:`RETRIES`: a worker
killed mid-run costs a re-run of the tasks it held (Dask reschedules them on the other
workers), never a result, and because a run's seed is fixed by the study
(:mod:`.seeds`) the re-run gives the same numbers.
"""
from __future__ import annotations

import logging
import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from rins_common.errors import UserError

from .task import probe_task

#: Re-submissions of a task whose worker was lost (besides Dask's own rescheduling).
RETRIES = 2

#: Seconds to connect to a scheduler, and to wait for its first worker.
CONNECT_TIMEOUT_S = 10.0
WORKER_TIMEOUT_S = 60.0

_ADDRESS = re.compile(r"^(?:(tcp|tls|inproc|ws|wss)://)?[^\s/:]+(?::\d+)?$")


class StudyError(RuntimeError):
    """A failure of the study's machinery (not of one run): exit status 1."""


def default_workers() -> int:
    """The machine's cores available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # not on Linux
        return os.cpu_count() or 1


def normalize_address(address: str) -> str:
    """``host:port`` -> ``tcp://host:port``; anything else that is not an address is
    bad input."""
    text = address.strip()
    if not _ADDRESS.match(text):
        raise UserError(f"--scheduler: {address!r} is not allowed; expected the address of a "
                        "Dask scheduler, e.g. tcp://HOST:8786")
    return text if "://" in text else f"tcp://{text}"


@dataclass
class Engine:
    """An open connection to a cluster (see :func:`open_engine`)."""

    client: Any
    scheduler: str          # "local" or the address
    workers: int

    def describe(self) -> dict[str, Any]:
        """The summary's ``engine``."""
        return {"scheduler": self.scheduler, "workers": self.workers}


def _connect(address: str) -> tuple[Any, int]:
    from distributed import Client

    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UserError(f"--scheduler: cannot connect to {address!r} ({exc}); start one with "
                        "'dask scheduler' and workers with 'dask worker ADDRESS'") from None
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
    except (OSError, TimeoutError):
        client.close()
        raise StudyError(f"the scheduler {address} has no worker after {WORKER_TIMEOUT_S:.0f} s; "
                         "start some with 'dask worker ADDRESS'") from None
    return client, len(client.scheduler_info(n_workers=-1)["workers"])


def _probe(client: Any, where: str) -> None:
    """Every worker must import the study code (rins installed, setup.bash sourced)."""
    try:
        client.run(probe_task)
    except Exception as exc:  # whatever a worker raised while importing rins_tools
        raise StudyError(f"a worker of {where} cannot run rins tasks ({type(exc).__name__}: "
                         f"{exc}); start the workers in the rins environment "
                         "(source install/setup.bash first)") from None


@contextmanager
def open_engine(workers: int | None = None, scheduler: str | None = None) -> Iterator[Engine]:
    """A cluster for the duration of a ``with`` block.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the embedded cluster (default: :func:`default_workers`).
    scheduler : str, optional
        Address of an existing scheduler; then ``workers`` is ignored and the engine's
        ``workers`` is the number of workers connected at the start.

    Raises
    ------
    UserError
        A bad ``workers`` or an unreachable address.
    StudyError
        No worker, or workers that cannot import the study code.
    """
    cluster = None
    if scheduler:
        address = normalize_address(scheduler)
        client, n = _connect(address)
        label = address
    else:
        n = default_workers() if workers is None else int(workers)
        if n < 1:
            raise UserError(f"--workers: {n} is not allowed; expected an integer >= 1")
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster, set_as_default=False)
        label = "local"
    try:
        _probe(client, label if scheduler else "the local cluster")
        yield Engine(client, label, n)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


__all__ = ["RETRIES", "StudyError", "Engine", "open_engine", "default_workers",
           "normalize_address"]
