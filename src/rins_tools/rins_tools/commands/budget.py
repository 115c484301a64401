"""``./rins budget``: every term of a scenario's error set against a radial-error target.

Deterministic terms by the linear model (per-unit responses times the scenario's values,
:mod:`rins_analytic.schemes`), random terms by the covariance tracker, each alone; ranked
by their contribution to the radial error at the end of the duration and at the peak;
the total (combined deterministic + the random P-quantile); the sensitivity per unit of
each; and two allocations (equal share, proportional) that meet ``--target`` at
``--confidence``, written as scenario YAML files ``./rins batch`` and ``./rins montecarlo``
accept. Method and quantile: :mod:`rins_analytic.budget`, docs/design-tools.md.
"""
from __future__ import annotations

import argparse
import copy
import csv
import json
import re
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from rins_common.errors import UserError
from rins_common.units import HOUR, NMI

#: Units ``--target`` accepts, in metres.
DIST_UNITS: dict[str, float] = {"m": 1.0, "km": 1000.0, "nmi": NMI}
_DIST = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([a-zA-Z]*)\s*$")
MODES: tuple[str, ...] = ("equal", "proportional")


def parse_distance(text: str, what: str = "--target") -> float:
    """Metres from ``1nmi``, ``500m``, ``2km`` (a unit is required; > 0)."""
    m = _DIST.match(str(text))
    allowed = "a positive number with a unit: " + ", ".join(DIST_UNITS) + " (e.g. 1nmi, 500m)"
    if not m:
        raise UserError(f"{what}: {text!r} is not a distance; expected {allowed}")
    if not m.group(2):
        raise UserError(f"{what}: {text!r} has no unit; expected {allowed}")
    if m.group(2) not in DIST_UNITS:
        raise UserError(f"{what}: unit {m.group(2)!r} of {text!r} is not known; expected {allowed}")
    value = float(m.group(1)) * DIST_UNITS[m.group(2)]
    if value <= 0:
        raise UserError(f"{what}: {text!r} is not allowed; expected {allowed}")
    return value


def _probability(text: str) -> float:
    from rins_analytic.budget import check_confidence

    try:
        value = float(text)
    except ValueError:
        value = text  # type: ignore[assignment]
    return check_confidence(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``./rins budget`` (the scenario options are added by the CLI)."""
    parser.add_argument("--target", metavar="DIST", required=True,
                        help="radial-error target with its unit: 1nmi, 500m, 2km")
    parser.add_argument("--confidence", metavar="P", default="0.95",
                        help="probability the radial error stays within the target "
                             "(default 0.95)")
    parser.add_argument("--terms", metavar="T1,T2,...", default=None,
                        help="restrict to these terms of the scenario's error set")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="write budget.md, budget.csv, allocation-*.yaml to DIR "
                             "(must not exist; default bags/budget-<scenario>-<time>)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the summary as JSON to FILE")


def _rows(b, c) -> list[dict[str, Any]]:
    """One row per term, sorted by the peak contribution (largest first)."""
    rows = []
    for i, t in enumerate(b.det_terms):
        rows.append({"term": t.name, "kind": "deterministic", "key": t.scenario_key,
                     "value": float(b.det_values[i]), "unit": t.unit_label.split(" ", 1)[-1],
                     "final_m": float(c.det_final_m[i]), "peak_m": float(c.det_peak_m[i]),
                     "sensitivity_peak_m_per_unit": float(b.det_per_unit_peak_m[i]),
                     "sensitivity_unit": t.unit_label})
    for j, r in enumerate(b.rand_terms):
        v = float(b.rand_values[j])
        rows.append({"term": r.name, "kind": "random (1-sigma)", "key": r.name, "value": v,
                     "unit": r.unit_label, "final_m": float(c.rand_final_m[j]),
                     "peak_m": float(c.rand_peak_m[j]),
                     "sensitivity_peak_m_per_unit": float(c.rand_peak_m[j]) / v,
                     "sensitivity_unit": f"1 {r.unit_label} (P-quantile)"})
    rows.sort(key=lambda r: -r["peak_m"])
    for k, r in enumerate(rows):
        r["rank_peak"] = k + 1
    for k, r in enumerate(sorted(rows, key=lambda r: -r["final_m"])):
        r["rank_final"] = k + 1
    return rows


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def allocated_values(scenario, b, alloc) -> dict[str, Any]:
    """The scenario's values with the allocated specification (a plain mapping)."""
    data = _plain(copy.deepcopy(dict(scenario.values)))
    for t, v in zip(b.det_terms, alloc.det_values):
        sec = data["imu"][t.sensor]
        if t.component in ("x", "y", "z"):
            sec[t.key][("x", "y", "z").index(t.component)] = float(v)
        else:
            sec[t.key][t.component] = float(v)
    for r, v in zip(b.rand_terms, alloc.rand_values):
        data["imu"][r.sensor][r.key] = float(v)
    data["description"] = (f"{scenario.name} with the {alloc.mode}-share allocation of "
                           f"./rins budget (bound {alloc.bound_peak_m:.1f} m)")
    return data


def compute(scenario, duration_s: float, target_m: float, p: float, terms=None) -> dict:
    """Budget, contributions and both allocations; everything the outputs need."""
    from rins_analytic.budget import allocate, compute_budget, contributions

    if scenario.vehicle.moving:
        raise UserError(f"--scenario: vehicle.motion {scenario.vehicle.motion!r} is not "
                        "allowed with budget; allowed: a moored scenario (static vehicle), "
                        "the linear model is linearised about it")
    t0 = time.perf_counter()
    b = compute_budget(scenario, duration_s, names=terms)
    c = contributions(b, p)
    allocs = {m: allocate(b, target_m, p, m) for m in MODES}
    return {"budget": b, "contributions": c, "allocations": allocs,
            "rows": _rows(b, c), "wall_s": time.perf_counter() - t0}


def summary(scenario, duration_s: float, target_m: float, p: float, res: dict) -> dict:
    """The summary JSON of ``budget`` (documented in docs/design-tools.md)."""
    from rins_analytic.budget import radial_quantile

    b, c = res["budget"], res["contributions"]
    k = float(radial_quantile([[[1.0, 0.0], [0.0, 1.0]]], p)[0])
    return {"mode": "budget", "scenario": scenario.name, "duration_s": duration_s,
            "target_m": target_m, "confidence": p, "rayleigh_k": k,
            "deterministic_m": {"final": float(c.deterministic_m[-1]),
                                "peak": float(c.deterministic_m.max()),
                                "peak_1s_grid": b.combined_peak_1s_m},
            "random_m": {"final": float(c.random_m[-1]), "peak": float(c.random_m.max())},
            "total_m": {"final": float(c.total_m[-1]), "peak": float(c.total_m.max())},
            "meets_target": bool(c.total_m.max() <= target_m),
            "unallocated_peak_m": float(abs(b.other_ne_m[:, 0] + 1j * b.other_ne_m[:, 1]).max()),
            "terms": res["rows"],
            "allocations": {m: {"bound_peak_m": a.bound_peak_m,
                                "scale": dict(zip([t.name for t in b.det_terms]
                                                  + [r.name for r in b.rand_terms],
                                                  [float(x) for x in a.det_scale]
                                                  + [float(x) for x in a.rand_scale]))}
                            for m, a in res["allocations"].items()},
            "wall_s": res["wall_s"]}


def markdown(s: dict) -> str:
    """The summary's tables as markdown."""
    d, r, t = s["deterministic_m"], s["random_m"], s["total_m"]
    lines = [f"Budget of {s['scenario']} over {s['duration_s'] / HOUR:g} h, target "
             f"{s['target_m']:.1f} m ({s['target_m'] / NMI:.3g} nmi) at P = {s['confidence']:g} "
             f"(Rayleigh k = {s['rayleigh_k']:.3f})", "",
             "| | final [m] | peak [m] |", "|---|---:|---:|",
             f"| deterministic, combined (linear model, all terms) | {d['final']:.4g} | "
             f"{d['peak']:.4g} |",
             f"| random, P-quantile of the radial error | {r['final']:.4g} | {r['peak']:.4g} |",
             f"| total (deterministic + random) | {t['final']:.4g} | {t['peak']:.4g} |",
             f"| unallocated (outside the term catalogue) | | {s['unallocated_peak_m']:.3g} |",
             "", "| rank (peak) | term | kind | value | final [m] | peak [m] | "
             "sensitivity [m per unit] | unit | equal | proportional |",
             "|---:|---|---|---:|---:|---:|---:|---|---:|---:|"]
    al = s["allocations"]
    for row in s["terms"]:
        n = row["term"]
        lines.append(f"| {row['rank_peak']} | {n} | {row['kind']} | {row['value']:.4g} | "
                     f"{row['final_m']:.4g} | {row['peak_m']:.4g} | "
                     f"{row['sensitivity_peak_m_per_unit']:.4g} | {row['sensitivity_unit']} | "
                     f"{row['value'] * al['equal']['scale'][n]:.4g} | "
                     f"{row['value'] * al['proportional']['scale'][n]:.4g} |")
    lines += ["", "Allocations (columns equal / proportional: the allocated values; bound at "
              "the peak " + ", ".join(f"{m} {a['bound_peak_m']:.1f} m" for m, a in al.items())
              + ")"]
    return "\n".join(lines) + "\n"


def write_outputs(out: Path, scenario, s: dict, res: dict) -> list[Path]:
    """``budget.md``, ``budget.csv``, ``allocation-equal.yaml``,
    ``allocation-proportional.yaml`` under ``out``."""
    out.mkdir(parents=True, exist_ok=False)
    (out / "budget.md").write_text(markdown(s))
    with open(out / "budget.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(s["terms"][0]) if s["terms"] else ["term"])
        w.writeheader()
        w.writerows(s["terms"])
    paths = [out / "budget.md", out / "budget.csv"]
    for m, a in res["allocations"].items():
        p = out / f"allocation-{m}.yaml"
        p.write_text(yaml.safe_dump(allocated_values(scenario, res["budget"], a),
                                    sort_keys=False))
        paths.append(p)
    return paths


def cmd_budget(args: argparse.Namespace) -> int:
    """Entry point of ``./rins budget``."""
    from ..scenario import load_scenario
    from ..summary import check_json_target
    from .montecarlo import default_out_dir

    target = parse_distance(args.target)
    p = _probability(args.confidence)
    check_json_target(args.json)
    scenario = load_scenario(args.scenario, args.overrides, args.duration)
    out = Path(args.out) if args.out else default_out_dir("budget", scenario.name)
    if out.exists():
        raise UserError(f"--out: {str(out)!r} exists; allowed: a directory that does not exist")
    terms = None if args.terms is None else [n.strip() for n in args.terms.split(",")
                                             if n.strip()]
    res = compute(scenario, float(scenario.duration_s), target, p, terms)
    s = summary(scenario, float(scenario.duration_s), target, p, res)
    print(markdown(s), end="")
    paths = write_outputs(out, scenario, s, res)
    if args.json:
        Path(args.json).write_text(json.dumps(s, indent=1))
        paths.append(Path(args.json))
    print(f"budget: {s['wall_s']:.1f} s; wrote " + ", ".join(str(x) for x in paths))
    return 0
