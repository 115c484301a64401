"""The linear error model against the simulation on a ship (prints; never asserts).

    python bench/bench_vehicle_analytic.py [--duration DUR] [--scenario NAME ...]

Issue 13's target: "Linear model vs simulation on ship-transit with every deterministic
error of navgrade: within 1 % of the peak over 24 h". For each scenario (default
``ship-transit``, ``ship-moored`` and :data:`POLAR`, ``polar-transit`` with navgrade's
errors: over the pole the model runs in ECEF, :mod:`rins_analytic.ecef`; each over its
own duration unless ``--duration``) every noise term of the sensor specification is set
to 0 (:data:`rins_imu_sim.config.NOISE_TERMS`: ARW, VRW, bias instabilities, rate random
walk, quantization); what remains is every deterministic error of ``navgrade`` (random
constants drawn from ``imu.seed`` as the simulation draws them, temperature terms on),
and the INS starts from the true state (``ins.alignment=truth``: the linear model knows no
alignment residual).
Then the batch simulation (:func:`rins_tools.batch.simulate`) and the linear model
(:func:`rins_analytic.run_linear_model`, moving-base terms) run over the same span, and
for E, N and the radial error the peak of the simulation and ``max |linear - M&S| / peak``
are printed, with the CPU time of each.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import rins_analytic as an
from rins_imu_sim.config import NOISE_TERMS
from rins_tools.scenario import load_scenario

#: ``--set`` overrides that switch off every noise term (what remains is deterministic).
NOISE_OFF: tuple[str, ...] = tuple(f"imu.{t.sensor}.{t.key}=0" for t in NOISE_TERMS)


def truth_alignment() -> tuple[str, ...]:
    """``ins.alignment=truth`` where the INS has a self-alignment (the linear model starts
    from the true state plus the ``ins.initial_*`` errors, not from an alignment's
    residual; ship-moored aligns by gyrocompass)."""
    from rins_ins.config import SECTION

    return ("ins.alignment=truth",) if SECTION.child("alignment") is not None else ()


#: The pseudo-scenario name of ``polar-transit`` carrying ``ship-transit``'s IMU (navgrade).
POLAR = "polar-navgrade"


def load(name: str, sets: tuple[str, ...], duration: str | None):
    """The scenario ``name`` (or :data:`POLAR`) with ``sets`` and ``duration``."""
    if name != POLAR:
        return load_scenario(name, sets, duration)
    import copy

    from rins_common.config import parse_duration, set_dotted
    from rins_tools.scenario import from_dict, parse_set

    data = copy.deepcopy(dict(load_scenario("polar-transit").values))
    data["imu"] = copy.deepcopy(load_scenario("ship-transit").values["imu"])
    data["description"] = "polar-transit with navgrade's IMU errors"
    for item in sets:
        set_dotted(data, *parse_set(item))
    if duration is not None:
        data["duration_s"] = parse_duration(duration)
    return from_dict(POLAR, data)


def compare(name: str, duration: str | None, sets: tuple[str, ...] = ()) -> dict:
    """Linear model vs simulation for one scenario with its noise off.

    Returns a dict: per axis (``E``, ``N``, ``radial``) ``(peak_m, max_diff_m)``, and the
    CPU seconds ``cpu_linear``, ``cpu_sim``.
    """
    from rins_tools.batch import simulate

    sc = load(name, NOISE_OFF + truth_alignment() + tuple(sets), duration)
    c0 = time.process_time()
    lin = an.run_linear_model(sc)
    c1 = time.process_time()
    sim = simulate(sc)
    c2 = time.process_time()
    k = np.searchsorted(lin.t_ns, sim.t_ns)
    if not np.array_equal(lin.t_ns[np.minimum(k, len(lin.t_ns) - 1)], sim.t_ns):
        raise RuntimeError("linear model and simulation stamps differ")
    e = sim.errors
    out: dict = {"cpu_linear": c1 - c0, "cpu_sim": c2 - c1}
    for label, a, b in (("E", lin.east_m, e.lon_error_m), ("N", lin.north_m, e.lat_error_m),
                        ("radial", lin.radial_m, e.radial_error_m)):
        b = np.asarray(b, dtype=float)
        out[label] = (float(np.abs(b).max()), float(np.abs(a[k] - b).max()))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", default=None,
                    help="default: each scenario's own (24 h; polar-transit 12 h)")
    ap.add_argument("--scenario", action="append", default=None)
    args = ap.parse_args()
    names = args.scenario or ["ship-transit", "ship-moored", POLAR]
    print("== linear model vs simulation, navgrade deterministic errors (noise off), "
          f"{args.duration or 'own duration'} ==")
    for name in names:
        r = compare(name, args.duration)
        parts = [f"{ax} peak {r[ax][0]:8.2f} m, |lin-M&S| {r[ax][1]:.3g} m = "
                 f"{100 * r[ax][1] / r[ax][0]:.3f} %" for ax in ("E", "N", "radial")]
        print(f"{name:14s} " + " | ".join(parts)
              + f"  (CPU linear {r['cpu_linear']:.1f} s, simulation {r['cpu_sim']:.1f} s)")


if __name__ == "__main__":
    main()
