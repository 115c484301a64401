"""``./rins schemes``: which error term survives which rotation scheme.

For each sequence and each unit error term of :data:`rins_analytic.schemes.TERMS` the
peak radial and peak latitude error over the duration per documented unit, from the
linear model (every cell, all terms of a sequence in one vectorised run), with the batch
simulation confirming a documented sample of cells (:data:`SIM_CELLS`) over
``--sim-duration``. Writes to ``--out`` (default ``bags/schemes-<UTC time>/``):
``schemes.md`` and ``schemes.csv`` (the table), ``schemes.png`` (heat map of the peak
radial error, log scale), ``check.csv`` (linear model vs simulation on the sample), and
with ``--json FILE`` the contract's summary (docs/design-tools.md).
"""
from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rins_common.config import parse_duration
from rins_common.errors import UserError
from rins_common.units import HOUR

#: Sequences when ``--sequences`` is not given: every built-in.
DEFAULT_DURATION_S: float = 72 * HOUR
#: Cells the simulation confirms: the paper's two findings and a single-axis survivor
#: (a bias along the rotation axis is not modulated). dual-continuous is left out until
#: the simulation's truth integrates two-axis turns (docs/design-tools.md).
SIM_CELLS: tuple[tuple[str, str], ...] = (
    ("yuan16", "gyro.bias.x"), ("yuan16", "gyro.misalignment.xz"),
    ("none", "gyro.bias.x"), ("none", "gyro.misalignment.xz"), ("single4", "gyro.bias.z"))
#: Scenario keys ``--set`` may change here (the site and the gimbal's rate and stops).
SET_PREFIXES: tuple[str, ...] = ("site.", "turntable.rate_deg_s", "turntable.stop_s",
                                 "turntable.accel_deg_s2", "imu.rate_hz", "ins.vertical")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``./rins schemes``."""
    parser.add_argument("--sequences", metavar="A,B,...", default=None,
                        help="rotation sequences (built-in names or schedule YAML files; "
                             "default: every built-in; none and yuan16 are always added)")
    parser.add_argument("--duration", metavar="DUR", default=None,
                        help="span the peaks are taken over: 90s, 30min, 2h, 14d or plain "
                             "seconds (default: 72h)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        dest="overrides",
                        help="site.*, turntable.rate_deg_s|stop_s|accel_deg_s2, imu.rate_hz, "
                             "ins.vertical (repeatable)")
    parser.add_argument("--terms", metavar="T1,T2,...", default=None,
                        help="error terms (default: all; see docs/design-tools.md)")
    parser.add_argument("--sim-duration", metavar="DUR", default="6h",
                        help="span of the simulation check of the sample cells (default 6h; "
                             "0 = no simulation)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="output directory (must not exist; default bags/schemes-<time>)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="write the summary JSON to FILE")


@dataclass
class SchemesTable:
    """Everything ``schemes`` computed: peaks [m] per (sequence, term)."""

    duration_s: float
    sequences: list[str]
    terms: tuple
    peak_radial_m: dict[str, list[float]]
    peak_lat_m: dict[str, list[float]]
    wall_s: float
    check: list[dict]


def _base_scenario(overrides: list[str], duration_s: float):
    from ..scenario import load_scenario

    for item in overrides:
        key = item.split("=", 1)[0].strip()
        if not key.startswith(SET_PREFIXES):
            raise UserError(f"--set: {key!r} is not allowed with schemes; allowed: "
                            + ", ".join(p + ("*" if p.endswith(".") else "")
                                        for p in SET_PREFIXES))
    return load_scenario("ideal", overrides, duration=str(duration_s))


def parse_sequences(text: str | None) -> list[str]:
    """Sequence names from ``A,B,...`` (validated), with none and yuan16 always in."""
    from rins_kinematics.schedule import BUILTIN

    names = list(BUILTIN) if text is None else [n.strip() for n in text.split(",") if n.strip()]
    for n in names:
        if n not in BUILTIN and not n.endswith((".yaml", ".yml")):
            raise UserError(f"--sequences: {n!r} is not a known sequence; allowed: "
                            + ", ".join(BUILTIN) + ", or a schedule YAML file (*.yaml)")
    for must in ("yuan16", "none"):
        if must not in names:
            names.append(must)
    return names


def _schedule(base, name: str):
    from rins_turntable.config import TurntableConfig

    tt = dict(base.values["turntable"], sequence=name)
    if name.endswith((".yaml", ".yml")):
        for k in ("rate_deg_s", "stop_s", "accel_deg_s2"):
            tt.pop(k, None)
    return TurntableConfig.from_dict(tt).schedule()


def compute(sequences: list[str], duration_s: float, overrides: list[str], terms=None,
            sim_duration_s: float = 0.0) -> SchemesTable:
    """The table (linear model, every cell) and the simulation check of :data:`SIM_CELLS`."""
    from rins_analytic.schemes import select_key_terms, select_terms, unit_responses

    t0 = time.perf_counter()
    base = _base_scenario(overrides, duration_s)
    keys = select_key_terms(terms)
    terms = select_terms(None if terms is None else
                         [n for n in terms if n not in {k.name for k in keys}])
    horizons = [duration_s] + ([sim_duration_s] if sim_duration_s else [])
    radial, lat, at_sim = {}, {}, {}
    for name in sequences:
        radial[name], lat[name] = [], []
        if terms:
            r = unit_responses(_schedule(base, name), base.site, terms, duration_s,
                               rate_hz=base.imu.rate_hz, vertical=base.ins.vertical,
                               horizons_s=horizons)
            radial[name] = r.peak_radial_m[0].tolist()
            lat[name] = r.peak_lat_m[0].tolist()
            at_sim[name] = (r.peak_radial_m[-1], r.peak_lat_m[-1])
        for k in keys:
            rad_k, lat_k = _key_term_peaks(overrides, name, k, duration_s)
            radial[name].append(rad_k)
            lat[name].append(lat_k)
    check = []
    if sim_duration_s:
        check = _simulate_cells(base, sequences, terms, sim_duration_s, at_sim)
    return SchemesTable(duration_s, sequences, tuple(terms) + tuple(keys), radial, lat,
                        time.perf_counter() - t0, check)


def _key_term_peaks(overrides: list[str], sequence: str, term, duration_s: float
                    ) -> tuple[float, float]:
    """Peak radial and peak |latitude| error [m] of one unit's own error source alone
    (:class:`rins_analytic.schemes.KeyTerm`) under ``sequence``: the linear model of the
    whole scenario (``rins_analytic.runner``), which carries these terms."""
    from rins_analytic.runner import run_linear_model

    from ..scenario import load_scenario

    sets = list(overrides) + [f"turntable.sequence={sequence}", term.override]
    if sequence.endswith((".yaml", ".yml")):
        sets = [s for s in sets if not s.startswith(("turntable.rate_deg_s", "turntable.stop_s",
                                                     "turntable.accel_deg_s2"))]
    try:
        res = run_linear_model(load_scenario("ideal", sets, duration=str(duration_s)))
    except (UserError, ValueError):
        # a term the truth does not model with this sequence (e.g. a lever arm or a servo
        # error with simultaneous two-axis turns): no number rather than a wrong one
        return math.nan, math.nan
    return float(np.max(res.radial_m)), float(np.max(np.abs(res.north_m)))


def _simulate_cells(base, sequences, terms, sim_duration_s: float, at_sim) -> list[dict]:
    """The batch simulation of each sample cell at one unit, beside the linear model."""
    from ..batch import simulate
    from ..scenario import from_dict

    names = [t.name for t in terms]
    rows = []
    for seq, tname in SIM_CELLS:
        if seq not in sequences or tname not in names:
            continue
        t = terms[names.index(tname)]
        data = {k: v for k, v in base.values.items()}
        data["duration_s"] = sim_duration_s
        data["turntable"] = dict(base.values["turntable"], sequence=seq)
        imu = dict(base.values["imu"])
        sec = dict(imu[t.sensor])
        sec[t.key] = _unit_value(t, sec[t.key])
        imu[t.sensor] = sec
        data["imu"] = imu
        res = simulate(from_dict(f"schemes-{seq}-{tname}", data))
        e = res.errors
        sim_rad = float(np.max(e.radial_error_m))
        sim_lat = float(np.max(np.abs(e.lat_error_m)))
        lin_rad, lin_lat = (float(a[names.index(tname)]) for a in at_sim[seq])
        rows.append({"sequence": seq, "term": tname, "duration_s": sim_duration_s,
                     "linear_peak_radial_m": lin_rad, "sim_peak_radial_m": sim_rad,
                     "linear_peak_lat_m": lin_lat, "sim_peak_lat_m": sim_lat,
                     "radial_diff_pct": 100.0 * abs(sim_rad - lin_rad) / max(sim_rad, 1e-300)})
    return rows


def _unit_value(t, old):
    if t.component in ("x", "y", "z"):
        v = list(old)
        v["xyz".index(t.component)] = t.unit
        return v
    return dict(old, **{t.component: t.unit})


def summary(table: SchemesTable) -> dict:
    """The contract's summary JSON of ``schemes``."""
    names = [t.name for t in table.terms]
    return {"mode": "schemes", "duration_s": table.duration_s,
            "unit": {t.name: t.unit_label for t in table.terms},
            "peak_radial_error_m": {s: dict(zip(names, map(_finite, table.peak_radial_m[s])))
                                    for s in table.sequences},
            "peak_lat_error_m": {s: dict(zip(names, map(_finite, table.peak_lat_m[s])))
                                 for s in table.sequences},
            "check": table.check, "wall_s": table.wall_s}


def _finite(v: float) -> float | None:
    """A cell for the JSON: None where the term is not modelled with the sequence."""
    return v if math.isfinite(v) else None


def _cell(v: float, spec: str) -> str:
    return format(v, spec) if math.isfinite(v) else "n/a"


def markdown(table: SchemesTable) -> str:
    """The table as markdown: one row per term, peak radial / peak latitude per sequence."""
    head = "| term | unit | " + " | ".join(f"{s} radial / lat [m]" for s in table.sequences)
    lines = [f"Peak errors per unit over {table.duration_s / HOUR:g} h (linear model)", "",
             head + " |", "|---|---|" + "---:|" * len(table.sequences)]
    for i, t in enumerate(table.terms):
        cells = " | ".join(f"{_cell(table.peak_radial_m[s][i], '.3g')} / "
                           f"{_cell(table.peak_lat_m[s][i], '.3g')}" for s in table.sequences)
        effect = getattr(t, "effect", "position")
        note = "" if effect == "position" else f" ({effect})"
        lines.append(f"| {t.name}{note} | {t.unit_label} | {cells} |")
    if any(not math.isfinite(v) for s in table.sequences for v in table.peak_radial_m[s]):
        lines += ["", "n/a: the term is not modelled with that sequence (a lever arm, servo or "
                  "gimbal-geometry error with simultaneous two-axis turns)."]
    if table.check:
        lines += ["", "Simulation check (one unit, batch engine):", "",
                  "| sequence | term | span [h] | linear radial [m] | sim radial [m] | diff [%] |",
                  "|---|---|---:|---:|---:|---:|"]
        for c in table.check:
            lines.append(f"| {c['sequence']} | {c['term']} | {c['duration_s'] / HOUR:g} | "
                         f"{c['linear_peak_radial_m']:.4g} | {c['sim_peak_radial_m']:.4g} | "
                         f"{c['radial_diff_pct']:.3f} |")
    return "\n".join(lines) + "\n"


def write_outputs(table: SchemesTable, out: Path) -> list[Path]:
    """``schemes.md``, ``schemes.csv``, ``check.csv`` and ``schemes.png`` under ``out``."""
    out.mkdir(parents=True, exist_ok=False)
    (out / "schemes.md").write_text(markdown(table))
    with open(out / "schemes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["term", "unit"] + [f"{s}:{q}" for s in table.sequences
                                       for q in ("peak_radial_m", "peak_lat_m")])
        for i, t in enumerate(table.terms):
            w.writerow([t.name, t.unit_label] + [f"{v:.6g}" for s in table.sequences
                                                 for v in (table.peak_radial_m[s][i],
                                                           table.peak_lat_m[s][i])])
    with open(out / "check.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(table.check[0]) if table.check else ["none"])
        w.writeheader()
        w.writerows(table.check)
    return [out / "schemes.md", out / "schemes.csv", out / "check.csv", heat_map(table, out)]


def heat_map(table: SchemesTable, out: Path) -> Path:
    """Heat map of log10(peak radial error per unit) [m], terms x sequences."""
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    from ..plots import save_figure

    data = np.array([table.peak_radial_m[s] for s in table.sequences]).T   # (terms, seqs)
    fig = Figure(figsize=(2.0 + 1.1 * len(table.sequences), 1.2 + 0.22 * len(table.terms)),
                 layout="constrained")
    ax = fig.subplots()
    pos = data[data > 0]
    norm = LogNorm(vmin=max(pos.min(), pos.max() * 1e-8), vmax=pos.max()) if pos.size else None
    im = ax.imshow(np.where(data > 0, data, np.nan), aspect="auto", cmap="viridis", norm=norm)
    ax.set_xticks(range(len(table.sequences)), table.sequences, rotation=30, ha="right")
    ax.set_yticks(range(len(table.terms)), [f"{t.name} ({t.unit_label})" for t in table.terms],
                  fontsize=7)
    ax.set_title(f"peak radial error per unit [m], {table.duration_s / HOUR:g} h")
    fig.colorbar(im, ax=ax, label="m")
    return save_figure(fig, out / "schemes.png")


def cmd_schemes(args: argparse.Namespace) -> int:
    """Entry point of ``./rins schemes``."""
    duration = parse_duration(args.duration) if args.duration else DEFAULT_DURATION_S
    sim = parse_duration(args.sim_duration, "--sim-duration") if args.sim_duration not in (
        "0", "0s") else 0.0
    out = Path(args.out) if args.out else Path("bags") / (
        "schemes-" + _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ"))
    if out.exists():
        raise UserError(f"--out: {str(out)!r} exists; allowed: a directory that does not exist")
    if args.json and not Path(args.json).resolve().parent.is_dir():
        raise UserError(f"--json: the directory of {args.json!r} does not exist")
    terms = None if args.terms is None else [n.strip() for n in args.terms.split(",")]
    if terms is not None:
        from rins_analytic.schemes import KEY_TERMS, select_terms
        try:
            select_terms([n for n in terms if n not in {k.name for k in KEY_TERMS}])
        except UserError as exc:
            raise UserError(f"--terms: {exc}; or one of the unit's own: "
                            + ", ".join(k.name for k in KEY_TERMS)) from None
    table = compute(parse_sequences(args.sequences), duration, list(args.overrides), terms,
                    min(sim, duration))
    print(markdown(table), end="")
    paths = write_outputs(table, out)
    if args.json:
        Path(args.json).write_text(json.dumps(summary(table), indent=1))
        paths.append(Path(args.json))
    print(f"linear model + simulation: {table.wall_s:.1f} s; wrote "
          + ", ".join(str(p) for p in paths))
    # n/a cells (a term not modelled with a sequence) are not a failure; a NaN of the model is
    n_imu = sum(1 for t in table.terms if not hasattr(t, "effect"))
    return 0 if all(math.isfinite(v) for s in table.sequences
                    for v in table.peak_radial_m[s][:n_imu]) else 1
