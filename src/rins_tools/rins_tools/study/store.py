"""A study's ``--out DIR``: results streamed as Parquet files as runs finish (ROS-free).

Layout::

    DIR/study.json                      the definition (what --resume compares)
    DIR/runs/p0000-r000000.parquet      one per finished run: its summary row
    DIR/series/p0000-r000000.parquet    one per successful run: its error series
    DIR/covariance/p0000.parquet        one per grid point: the INS's own 1-sigma
    DIR/summary.json, DIR/*.png         at the end

Every file is written to a hidden temporary name in its directory and renamed into place
(atomic on POSIX), the series before its row, so whatever a crash or a Ctrl-C leaves is
complete: a row means a finished run. Each directory reads as one table::

    pyarrow.parquet.read_table("DIR/runs")     # or pandas.read_parquet("DIR/runs")

(pyarrow skips names that start with ``.``, the temporaries).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from rins_common.errors import UserError

from .task import ROW_METRICS, SERIES_COLUMNS, RunResult

#: Schema of ``runs/``: one row per finished run.
RUN_SCHEMA = pa.schema(
    [("point", pa.int32()), ("run", pa.int32()), ("seed", pa.int64()), ("ok", pa.bool_()),
     ("error", pa.string()), ("set", pa.string())]
    + [(name, pa.float64()) for name in ROW_METRICS]
    + [("imu_samples", pa.int64()), ("fix_samples", pa.int64()), ("wall_s", pa.float64()),
       ("cpu_s", pa.float64()), ("worker", pa.string())])

#: Schema of ``series/``: the errors of one run at the study's sample times.
SERIES_SCHEMA = pa.schema(
    [("point", pa.int32()), ("run", pa.int32()), ("t_s", pa.float64()),
     ("checkpoint", pa.bool_())] + [(name, pa.float64()) for name in SERIES_COLUMNS])

#: Schema of ``covariance/``: the INS's own position covariance at the same times.
COVARIANCE_SCHEMA = pa.schema(
    [("point", pa.int32()), ("t_s", pa.float64()), ("sigma_north_m", pa.float64()),
     ("sigma_east_m", pa.float64()), ("cov_en_m2", pa.float64())])

DEFINITION_FILE = "study.json"


def run_name(point: int, run: int) -> str:
    return f"p{point:04d}-r{run:06d}.parquet"


def write_atomic(table: pa.Table, path: Path) -> None:
    """Write ``table`` to ``path`` via a hidden temporary in the same directory."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _diff(old: Any, new: Any, path: str = "") -> str | None:
    """The first dotted path where two JSON values differ, with both values."""
    if isinstance(old, dict) and isinstance(new, dict):
        for k in list(old) + [k for k in new if k not in old]:
            d = _diff(old.get(k), new.get(k), f"{path}.{k}" if path else str(k))
            if d:
                return d
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new)):
            d = _diff(a, b, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if old == new else f"{path or 'definition'}: {old!r} in the study, {new!r} now"


class StudyStore:
    """The output directory of one study.

    Parameters
    ----------
    root : path
        ``--out DIR``.
    identity : dict
        :meth:`StudyDefinition.identity` of the study.
    resume : bool
        Continue the study in ``root`` (its definition must equal ``identity``);
        otherwise ``root`` must not exist or be empty.
    """

    def __init__(self, root: str | Path, identity: dict[str, Any], resume: bool):
        self.root = Path(root)
        self.identity = json.loads(json.dumps(identity))   # as it reads back
        meta = self.root / DEFINITION_FILE
        if resume and meta.is_file():
            self._check(json.loads(meta.read_text()))
        elif self.root.exists() and (not self.root.is_dir() or any(self.root.iterdir())):
            what = "is not a study directory" if resume else "already exists"
            raise UserError(f"--out: {str(self.root)!r} {what}; choose a new directory"
                            + ("" if resume else " or continue it with --resume"))

    def create(self) -> None:
        """Create the directory and its definition file (when new)."""
        meta = self.root / DEFINITION_FILE
        for sub in ("runs", "series", "covariance"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        if not meta.is_file():
            tmp = meta.with_name(f".{meta.name}.tmp")
            tmp.write_text(json.dumps(self.identity, indent=1) + "\n")
            os.replace(tmp, meta)

    def _check(self, stored: dict[str, Any]) -> None:
        d = _diff(stored, self.identity)
        if d:
            raise UserError(f"--resume: the study in {str(self.root)!r} has another definition "
                            f"({d}); use the same options or a new --out directory")

    def write_run(self, result: RunResult, set_json: str, checkpoints_t_s: list[float]) -> None:
        """Write one finished run (its series first, then its row)."""
        name = run_name(result.point, result.run)
        if result.ok:
            write_atomic(series_table(result, checkpoints_t_s), self.root / "series" / name)
        write_atomic(row_table(result, set_json), self.root / "runs" / name)

    def write_covariance(self, cov: dict[str, Any]) -> None:
        n = len(cov["t_s"])
        table = pa.table({"point": pa.array([cov["point"]] * n, pa.int32()),
                          "t_s": cov["t_s"], "sigma_north_m": cov["sigma_north_m"],
                          "sigma_east_m": cov["sigma_east_m"], "cov_en_m2": cov["cov_en_m2"]},
                         schema=COVARIANCE_SCHEMA)
        write_atomic(table, self.root / "covariance" / f"p{cov['point']:04d}.parquet")

    def finished_runs(self) -> dict[tuple[int, int], RunResult]:
        """The successful runs already in the directory (failed ones are run again)."""
        out: dict[tuple[int, int], RunResult] = {}
        for f in sorted((self.root / "runs").glob("p*-r*.parquet")):
            row = pq.read_table(f).to_pylist()[0]
            if not row["ok"] or not (self.root / "series" / f.name).is_file():
                continue
            s = pq.read_table(self.root / "series" / f.name).to_pydict()
            series = {k: np.asarray(s[k], dtype=float) for k in ("t_s", *SERIES_COLUMNS)}
            metrics = {k: row[k] for k in (*ROW_METRICS, "imu_samples", "fix_samples")}
            out[(row["point"], row["run"])] = RunResult(
                row["point"], row["run"], row["seed"], True, "", metrics, series,
                row["wall_s"], row["worker"], row["cpu_s"])
        return out

    def covariances(self) -> dict[int, dict[str, Any]]:
        """The covariance of every grid point already in the directory."""
        out: dict[int, dict[str, Any]] = {}
        for f in sorted((self.root / "covariance").glob("p*.parquet")):
            c = pq.read_table(f).to_pydict()
            point = int(c["point"][0])
            out[point] = {"point": point, "ok": True, "error": "",
                          **{k: np.asarray(c[k], dtype=float) for k in
                             ("t_s", "sigma_north_m", "sigma_east_m", "cov_en_m2")}}
        return out


def row_table(result: RunResult, set_json: str) -> pa.Table:
    m = result.metrics
    row = {"point": result.point, "run": result.run, "seed": result.seed, "ok": result.ok,
           "error": result.error, "set": set_json,
           **{k: m.get(k) for k in ROW_METRICS},
           "imu_samples": m.get("imu_samples"), "fix_samples": m.get("fix_samples"),
           "wall_s": result.wall_s, "cpu_s": result.cpu_s, "worker": result.worker}
    return pa.Table.from_pylist([row], schema=RUN_SCHEMA)


def series_table(result: RunResult, checkpoints_t_s: list[float]) -> pa.Table:
    s = result.series
    n = len(s["t_s"])
    cp = np.zeros(n, dtype=bool)
    t = np.asarray(s["t_s"], dtype=float)
    cp[np.abs(t[None, :] - np.asarray(checkpoints_t_s, dtype=float)[:, None]).argmin(axis=1)] = True
    return pa.table({"point": pa.array([result.point] * n, pa.int32()),
                     "run": pa.array([result.run] * n, pa.int32()), "t_s": s["t_s"],
                     "checkpoint": cp, **{k: s[k] for k in SERIES_COLUMNS}},
                    schema=SERIES_SCHEMA)


__all__ = ["RUN_SCHEMA", "SERIES_SCHEMA", "COVARIANCE_SCHEMA", "StudyStore", "run_name",
           "write_atomic", "row_table", "series_table"]
