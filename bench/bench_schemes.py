"""``./rins schemes`` figures: every built-in sequence, every unit term, 72 h.

Prints the wall time of the linear-model table (target: 24+ terms, all built-in
sequences, 72 h, under 60 s on this machine), the paper's two findings as cells, and
the simulation check of the sample cells. Run after ``source install/setup.bash``:
``.venv/bin/python bench/bench_schemes.py``.
"""
from __future__ import annotations

import time

from rins_kinematics.schedule import BUILTIN
from rins_tools.commands.schemes import compute

t0 = time.perf_counter()
lin = compute(list(BUILTIN), 72 * 3600.0, [], sim_duration_s=0.0)
wall_lin = time.perf_counter() - t0
names = [t.name for t in lin.terms]
print(f"linear model: {len(lin.sequences)} sequences x {len(names)} terms, 72 h: "
      f"{wall_lin:.1f} s (target < 60 s)")
b, m = names.index("gyro.bias.x"), names.index("gyro.misalignment.xz")
y24 = compute(["yuan16"], 24 * 3600.0, [], ["gyro.bias.x", "gyro.misalignment.xz"])
print(f"yuan16 24 h peak latitude: gyro.bias.x (0.01 deg/h) {y24.peak_lat_m['yuan16'][0]:.3f} m, "
      f"gyro.misalignment.xz at 5 arcsec {5 * y24.peak_lat_m['yuan16'][1]:.1f} m, ratio "
      f"{5 * y24.peak_lat_m['yuan16'][1] / y24.peak_lat_m['yuan16'][0]:.1f} (paper ~52-60)")
print(f"72 h peak radial, gyro.bias.x: yuan16 {lin.peak_radial_m['yuan16'][b]:.3g} m, "
      f"none {lin.peak_radial_m['none'][b]:.3g} m")
for s in lin.sequences:
    print(f"  {s:<18} gyro.misalignment.xz 72 h peak radial {lin.peak_radial_m[s][m]:8.3g} m")
t1 = time.perf_counter()
chk = compute(list(BUILTIN), 72 * 3600.0, [], sim_duration_s=6 * 3600.0)
print(f"with the simulation check (6 h, {len(chk.check)} cells): {time.perf_counter() - t1:.1f} s")
for c in chk.check:
    print(f"  {c['sequence']:<8} {c['term']:<22} linear {c['linear_peak_radial_m']:.5g} m, "
          f"sim {c['sim_peak_radial_m']:.5g} m, {c['radial_diff_pct']:.3f} %")
