"""``./rins analyze``: the analytic error model beside the simulation (the paper's Figs. 2-3).

For a scenario it evaluates

* **M&S**: the navigation equations simulated (the batch engine,
  :func:`rins_tools.batch.simulate`, the same cores as the node graph);
* **linear model**: the linear error model of eqs. (1)-(2) driven by every
  deterministic IMU error term (:func:`rins_analytic.runner.run_linear_model`; on a
  moving vehicle with the moving-base terms, :mod:`rins_analytic.moving`);
* **closed form** ("Equation"): the paper's superposed responses (eqs. 16-46,
  :mod:`rins_analytic.closed_form`), evaluated once per 720 s cycle as the paper plots,
  in full and with the paper's truncation (eq. 27 for Fig. 2, eq. 43 for Fig. 3);
  static vehicle only (a moving one gets a note instead),

and writes to ``--out`` (default ``bags/analysis-<scenario>-<UTC time>/``):

* ``latitude.png``: latitude error vs time, the three curves with the once-per-cycle
  samples (squares: M&S, triangles: closed form), as Figs. 2 and 3;
* ``position.png``: latitude/longitude error [m], [arcsec] and radial error [nmi]
  of M&S and the linear model;
* ``analysis.txt``: the table of peaks and agreements (also printed);
* ``cycles.csv``: the once-per-cycle samples of every curve.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rins_common.errors import UserError
from rins_common.units import NS


@dataclass
class Curve:
    """A latitude/longitude error history: times [s], north/east errors [m]."""

    label: str
    t_s: NDArray
    north_m: NDArray
    east_m: NDArray | None = None
    wall_s: float = 0.0


@dataclass
class Analysis:
    """Everything ``analyze`` computed (what the table and the plots show)."""

    scenario: object
    linear: Curve
    ms: Curve | None
    ms_note: str
    cycle_t_s: NDArray
    closed: NDArray | None            # full closed form at the cycle samples [m]
    closed_paper: NDArray | None      # the paper's truncation at the cycle samples [m]
    closed_coupled: NDArray | None    # full, with the Earth-rate-coupled Schuler frequency
    closed_dense: Curve | None        # full closed form every 60 s (for the plot)
    closed_note: str
    sigma: Curve | None = None        # 1-sigma north/east [m] from the covariance tracker
    sigma_note: str = ""
    rows: list[tuple[str, str]] = field(default_factory=list)


# --------------------------------------------------------------------------- pieces
def simulate_ms(scenario) -> tuple[Curve | None, str]:
    """The M&S curve: one call to the batch engine. ``(None, reason)`` if unavailable."""
    try:
        from rins_tools.batch import simulate
    except ImportError as exc:   # the batch engine is another package's work in progress
        return None, f"M&S not run: the batch engine is not available ({exc})"
    t0 = time.perf_counter()
    res = simulate(scenario)
    errs = res.errors
    get = (lambda k: errs[k]) if isinstance(errs, dict) else (lambda k: getattr(errs, k))
    t_s = np.asarray(res.t_ns, dtype=np.int64) / NS
    curve = Curve("M&S (navigation equations)", np.concatenate([[0.0], t_s]),
                  np.concatenate([[0.0], np.asarray(get("lat_error_m"), dtype=float)]),
                  np.concatenate([[0.0], np.asarray(get("lon_error_m"), dtype=float)]),
                  wall_s=time.perf_counter() - t0)
    return curve, ""


def closed_form_curves(scenario, t_cycle_s: NDArray, dense_step_s: float = 60.0):
    """Full and paper-truncated closed form at the cycle samples, full every 60 s.

    Returns ``(full, paper, coupled, dense_curve, note)``; arrays are None when the
    closed form does not apply (acceleration-limited turns, or no gyro term it covers).
    ``coupled`` is the full closed form with ``sqrt(w_s^2 + w_f^2)`` for ``w_s``.
    """
    from rins_analytic import closed_form as cf
    from rins_analytic.inputs import deterministic_config

    vehicle = getattr(scenario, "vehicle", None)
    if vehicle is not None and vehicle.moving:
        return None, None, None, None, (f"closed form not applicable: vehicle.motion "
                                        f"{vehicle.motion} (the paper's closed form is for the "
                                        "static vehicle, level and heading east)")
    imu = deterministic_config(scenario.imu)
    terms = cf.GyroTerms.from_imu(imu)
    site = scenario.site
    sched = scenario.turntable.schedule()
    notes = []
    if terms.other:
        notes.append("not in the closed form (linear model only): " + ", ".join(terms.other))
    if not terms.any:
        return None, None, None, None, "; ".join(["no gyro term the closed form covers"]
                                                 + notes)
    dur = float(scenario.duration_s)
    dense_t = np.arange(0.0, dur + 1e-9, dense_step_s)
    try:
        args = dict(bias_b=terms.bias, k_b=terms.k, asym_b=terms.asym, dyn_b=terms.dyn)
        full = cf.latitude_error_m(sched, site.lat_rad, site.height_m, t_cycle_s, **args)
        coupled = cf.latitude_error_m(sched, site.lat_rad, site.height_m, t_cycle_s,
                                      coupled=True, **args)
        dense = cf.latitude_error_m(sched, site.lat_rad, site.height_m, dense_t, **args)
        include = paper_truncation(terms)
        paper = (cf.latitude_error_m(sched, site.lat_rad, site.height_m, t_cycle_s,
                                     include=include, **args) if include else None)
    except ValueError as exc:
        return None, None, None, None, f"closed form not applicable: {exc}"
    return (full, paper, coupled, Curve("closed form (every 60 s)", dense_t, dense),
            "; ".join(notes))


def paper_truncation(terms) -> frozenset | None:
    """The inputs the paper keeps: eq. (27) for a bias alone, eq. (43) for a
    misalignment alone; None when the scenario is neither (no paper curve)."""
    from rins_analytic import closed_form as cf

    only_bias = not (np.any(terms.k) or np.any(terms.asym) or np.any(terms.dyn))
    only_mis = not (np.any(terms.bias) or np.any(terms.asym) or np.any(terms.dyn))
    if only_bias:
        return cf.PAPER_FIG2
    if only_mis:
        return cf.PAPER_FIG3
    return None


def _at(t_query: NDArray, t: NDArray, v: NDArray) -> NDArray:
    """Values of a series at the query times (exact stamps; nan where missing)."""
    idx = np.searchsorted(t, t_query)
    idx = np.clip(idx, 0, len(t) - 1)
    ok = np.abs(t[idx] - t_query) < 1e-6
    return np.where(ok, v[idx], np.nan)


def analyze(scenario, with_ms: bool = True) -> Analysis:
    """Evaluate M&S, the linear model and the closed form for ``scenario``."""
    from rins_analytic import closed_form as cf
    from rins_analytic.runner import run_linear_model

    lin = run_linear_model(scenario)
    linear = Curve("linear model (eqs. 1-2)", lin.t_s, lin.north_m, lin.east_m, lin.wall_s)
    if with_ms:
        ms, ms_note = simulate_ms(scenario)
    else:
        ms, ms_note = None, "M&S not run (--no-simulation)"
    sched = scenario.turntable.schedule()
    t_cyc = cf.cycle_times_s(sched, float(scenario.duration_s))
    t0 = time.perf_counter()
    full, paper, coupled, dense, note = closed_form_curves(scenario, t_cyc)
    if dense is not None:
        dense.wall_s = time.perf_counter() - t0
    a = Analysis(scenario, linear, ms, ms_note, t_cyc, full, paper, coupled, dense, note)
    a.sigma, a.sigma_note = sigma_curve(scenario)
    a.rows = table_rows(a)
    return a


def sigma_curve(scenario, step_s: float = 60.0) -> tuple[Curve | None, str]:
    """1-sigma latitude/longitude error [m] every ``step_s`` from the covariance tracker
    (None when the scenario has no stochastic term)."""
    from rins_analytic.covariance import CovarianceTracker
    from rins_analytic.runner import POLE_MARGIN_DEG, moving_vehicle, nears_pole

    tracker = CovarianceTracker.from_scenario(scenario, moving_base=True)
    if not tracker.enabled:
        return None, ""
    vehicle = moving_vehicle(scenario)
    if vehicle is not None and nears_pole(vehicle, np.array([0, round(scenario.duration_s * NS)])):
        return None, (f"not computed: the track comes within {POLE_MARGIN_DEG:g} deg of a pole, "
                      "where the covariance tracker's moving-base model (ENU) is singular; the "
                      "linear model above runs in ECEF there (docs/analytic.md)")
    t0 = time.perf_counter()
    t_s = np.arange(step_s, float(scenario.duration_s) + 1e-9, step_s)
    cov = tracker.position_covariances_enu(np.round(t_s * NS).astype(np.int64))
    curve = Curve("1-sigma (covariance)", np.concatenate([[0.0], t_s]),
                  np.sqrt(np.concatenate([[0.0], cov[:, 1, 1]])),
                  np.sqrt(np.concatenate([[0.0], cov[:, 0, 0]])),
                  wall_s=time.perf_counter() - t0)
    kinds = {1: "APPROXIMATED", 2: "DIAGONAL_KNOWN"}
    note = f"covariance type {kinds.get(tracker.covariance_type, tracker.covariance_type)}"
    if tracker.approximations:
        note += " (" + "; ".join(tracker.approximations) + ")"
    return curve, note


def _peak(t: NDArray, v: NDArray) -> tuple[float, float]:
    i = int(np.nanargmax(np.abs(v)))
    return float(v[i]), float(t[i])


def table_rows(a: Analysis) -> list[tuple[str, str]]:
    """``(name, value)`` rows of the text table."""
    sc = a.scenario
    rows: list[tuple[str, str]] = [
        ("scenario", f"{sc.name}: {sc.description}"),
        ("duration", f"{sc.duration_s:g} s ({sc.duration_s / 3600:.2f} h), "
         f"IMU {sc.imu.rate_hz:g} Hz, sequence {sc.turntable.sequence}")]
    rows += _linear_rows(a.linear)
    alignment = getattr(sc.ins, "alignment", "truth")
    if alignment != "truth":
        rows.append(("linear model note", f"ins.alignment {alignment}: the linear model starts "
                     "from the true state plus the ins.initial_* errors, not from the "
                     "alignment's residual (--set ins.alignment=truth to compare with M&S)"))
    ref_peak = abs(_peak(a.linear.t_s, a.linear.north_m)[0])
    if a.ms is not None:
        ref_peak = abs(_peak(a.ms.t_s, a.ms.north_m)[0])
        rows += _ms_rows(a.ms, a.linear, ref_peak)
    else:
        rows.append(("M&S", a.ms_note))
    rows += _closed_form_rows(a, ref_peak)
    if a.sigma is not None:
        rows.append(("final 1-sigma lat / lon error",
                     f"{a.sigma.north_m[-1]:.4g} m / {a.sigma.east_m[-1]:.4g} m; "
                     f"{a.sigma_note}; computed in {a.sigma.wall_s:.2f} s"))
    elif a.sigma_note:
        rows.append(("1-sigma lat / lon error", a.sigma_note))
    return rows


def _linear_rows(lin: Curve) -> list[tuple[str, str]]:
    """Peaks of the linear model."""
    peak_lin, t_lin = _peak(lin.t_s, lin.north_m)
    rows = [("peak |lat error| linear model",
             f"{abs(peak_lin):.4g} m ({peak_lin:+.4g} m at {t_lin / 3600:.2f} h); "
             f"computed in {lin.wall_s:.2f} s")]
    if lin.east_m is not None:
        pe, te = _peak(lin.t_s, lin.east_m)
        rows.append(("peak |lon error| linear model", f"{abs(pe):.4g} m at {te / 3600:.2f} h"))
    return rows


def _ms_rows(ms: Curve, lin: Curve, ref_peak: float) -> list[tuple[str, str]]:
    """Peak of the simulation and its agreement with the linear model."""
    peak_ms, t_ms = _peak(ms.t_s, ms.north_m)
    rows = [("peak |lat error| M&S", f"{abs(peak_ms):.4g} m ({peak_ms:+.4g} m at "
             f"{t_ms / 3600:.2f} h); simulated in {ms.wall_s:.1f} s")]
    lin_at = _at(ms.t_s, lin.t_s, lin.north_m)
    d = np.nanmax(np.abs(lin_at - ms.north_m))
    rows.append(("max |linear - M&S| (lat)", f"{d:.4g} m = {100 * d / ref_peak:.3f} % of "
                 "the M&S peak"))
    if ms.east_m is not None and lin.east_m is not None:
        lon_at = _at(ms.t_s, lin.t_s, lin.east_m)
        pe_ms = np.nanmax(np.abs(ms.east_m))
        d = np.nanmax(np.abs(lon_at - ms.east_m))
        rows.append(("max |linear - M&S| (lon)", f"{d:.4g} m = {100 * d / pe_ms:.3f} % of "
                     "the M&S peak"))
    return rows


def _closed_form_rows(a: Analysis, ref_peak: float) -> list[tuple[str, str]]:
    """The closed form at the cycle samples against the linear model and M&S."""
    rows: list[tuple[str, str]] = []
    lin = a.linear
    lin_cyc = _at(a.cycle_t_s, lin.t_s, lin.north_m)
    if a.closed is not None:
        pc, tc = _peak(a.cycle_t_s, a.closed)
        rows.append(("peak |lat error| closed form", f"{abs(pc):.4g} m at {tc / 3600:.2f} h "
                     f"({len(a.cycle_t_s)} cycle samples)"))
        d = np.nanmax(np.abs(a.closed - lin_cyc))
        rows.append(("max |closed form - linear| at cycles",
                     f"{d:.4g} m = {100 * d / ref_peak:.2f} % of the peak"))
        if a.ms is not None:
            ms_cyc = _at(a.cycle_t_s, a.ms.t_s, a.ms.north_m)
            d = np.nanmax(np.abs(a.closed - ms_cyc))
            rows.append(("max |closed form - M&S| at cycles",
                         f"{d:.4g} m = {100 * d / ref_peak:.2f} % of the peak"))
    if a.closed_coupled is not None:
        d = np.nanmax(np.abs(a.closed_coupled - lin_cyc))
        rows.append(("closed form, coupled Schuler freq.",
                     f"max |coupled - linear| {d:.4g} m = {100 * d / ref_peak:.2f} % of the peak "
                     "(w_s -> sqrt(w_s^2 + w_f^2))"))
    if a.closed_paper is not None:
        pp, tp = _peak(a.cycle_t_s, a.closed_paper)
        d = np.nanmax(np.abs(a.closed_paper - lin_cyc))
        rows.append(("closed form, paper's truncation",
                     f"peak {abs(pp):.4g} m at {tp / 3600:.2f} h; max |paper - linear| "
                     f"{d:.4g} m = {100 * d / ref_peak:.2f} % of the peak"))
    if a.closed_note:
        rows.append(("closed form note", a.closed_note))
    return rows


def format_table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows) + "\n"


def write_outputs(a: Analysis, out: Path) -> list[Path]:
    """The PNGs, the table and the cycle samples under ``out``."""
    from rins_tools import plots

    out.mkdir(parents=True, exist_ok=True)
    sc = a.scenario
    site = sc.site
    lin, ms = a.linear, a.ms
    series = []
    if ms is not None:
        series.append(plots.Series.from_metres(ms.label, ms.t_s, ms.north_m, ms.east_m, site,
                                               color="black", lw=1.2))
    series.append(plots.Series.from_metres(lin.label, lin.t_s, lin.north_m, lin.east_m, site,
                                           color="tab:blue", lw=1.0, ls="--"))
    every = "once per cycle" if sc.turntable.schedule().cycle_ns else "hourly (no rotation)"
    samples = []
    if ms is not None:
        samples.append((f"M&S, {every}", a.cycle_t_s,
                        _at(a.cycle_t_s, ms.t_s, ms.north_m),
                        {"marker": "s", "color": "black", "mfc": "none"}))
    if a.closed is not None:
        samples.append((f"Equation (closed form), {every}", a.cycle_t_s, a.closed,
                        {"marker": "^", "color": "tab:red", "ls": "-", "lw": 1.0}))
    if a.closed_paper is not None:
        samples.append(("Equation, the paper's truncation", a.cycle_t_s, a.closed_paper,
                        {"marker": "v", "color": "tab:orange", "ls": ":", "lw": 1.0}))
    title = f"{sc.name}: latitude error (M&S, linear model, closed form)"
    paths = [plots.comparison_figure(series, "lat_m", title, out / "latitude.png", samples)]
    pos_series = list(series)
    if a.sigma is not None:
        sg = a.sigma
        pos_series.append(plots.Series.from_metres("+1 sigma (covariance)", sg.t_s, sg.north_m,
                                                   sg.east_m, site, color="tab:gray", lw=0.8))
        pos_series.append(plots.Series.from_metres("-1 sigma", sg.t_s, -sg.north_m, -sg.east_m,
                                                   site, color="tab:gray", lw=0.8))
    paths.append(plots.error_figure(pos_series, ("lat_m", "lon_m", "lat_arcsec", "lon_arcsec",
                                                 "radial_nmi"), f"{sc.name}: position error",
                                    out / "position.png"))
    txt = format_table(a.rows)
    (out / "analysis.txt").write_text(txt)
    paths.append(out / "analysis.txt")
    cols = {"t_s": a.cycle_t_s, "linear_m": _at(a.cycle_t_s, lin.t_s, lin.north_m)}
    if ms is not None:
        cols["ms_m"] = _at(a.cycle_t_s, ms.t_s, ms.north_m)
    if a.closed is not None:
        cols["closed_form_m"] = a.closed
    if a.closed_paper is not None:
        cols["closed_form_paper_m"] = a.closed_paper
    data = np.column_stack(list(cols.values()))
    np.savetxt(out / "cycles.csv", data, delimiter=",", header=",".join(cols), comments="",
               fmt="%.9g")
    paths.append(out / "cycles.csv")
    return paths


def default_out_dir(scenario_name: str, root: Path) -> Path:
    """``bags/analysis-<scenario>-<UTC time>/`` under ``root`` (the repository, from
    ``RINS_ROOT``, or the working directory)."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in scenario_name)
    return root / "bags" / f"analysis-{safe}-{stamp}"


def cmd_analyze(args: argparse.Namespace) -> int:
    """Entry point of ``./rins analyze`` (see the module doc)."""
    from rins_tools.scenario import load_scenario

    scenario = load_scenario(args.scenario, getattr(args, "overrides", []) or [],
                             args.duration)
    out = Path(args.out) if args.out else default_out_dir(scenario.name, args.options.root_or("."))
    if out.exists() and not out.is_dir():
        raise UserError(f"--out: {str(out)!r} exists and is not a directory")
    a = analyze(scenario, with_ms=not getattr(args, "no_simulation", False))
    paths = write_outputs(a, out)
    sys.stdout.write(format_table(a.rows))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


__all__ = ["cmd_analyze", "analyze", "simulate_ms", "closed_form_curves", "write_outputs",
           "format_table", "Analysis", "Curve", "default_out_dir"]
