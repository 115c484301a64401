#!/usr/bin/env python3
"""Cost of the INS core per IMU sample (prints figures; never asserts).

    source install/setup.bash && .venv/bin/python bench/bench_ins_core.py [--samples N]

* the compiled strapdown kernel (:class:`rins_ins.strapdown.Strapdown`), per sample,
  for several chunk sizes (target < 0.3 us/sample so that 24 h at 100 Hz, 8.64 M
  samples, takes well under 10 s in the batch engine);
* the :class:`rins_ins.navigator.Navigator` around it: block frame with the gimbal as
  a function of time (the batch engine's call), block frame with a gimbal array (the
  node's call) and vehicle frame (vectorised un-rotation of every sample);
* the interpreted reference (``RINS_NO_JIT=1``) on a short span, for scale;
* the sample-pairing synchroniser (:class:`rins_ins.sync.StreamSync`), per sample.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_ins.config import InsConfig
from rins_ins.navigator import Navigator
from rins_ins.strapdown import Strapdown, initial_state
from rins_ins.sync import StreamSync
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth

RATE_HZ = 100.0


def best_of(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2_000_000, help="samples per timing")
    args = ap.parse_args()
    n = args.samples
    site, sched = Site(), yuan16()
    t = sample_times_ns(RATE_HZ, 0, n + 1)
    dth, dv = Truth(sched, site).increments(t)
    cfg = InsConfig()
    print(f"INS core, {n} samples of yuan16 at {RATE_HZ:g} Hz (outputs at "
          f"{cfg.output_rate_hz:g} Hz)")
    # compile outside the timing
    Strapdown(initial_state(site, cfg), cfg).update(t[:11], dth[:10], dv[:10])

    for chunk in (1_000, 10_000, 131_072, n):
        def run():
            sd = Strapdown(initial_state(site, cfg), cfg)
            for k0 in range(0, n, chunk):
                k1 = min(n, k0 + chunk)
                sd.update(t[k0:k1 + 1], dth[k0:k1], dv[k0:k1])
        s = best_of(run)
        print(f"  strapdown kernel, chunks of {chunk:>9d}: {s / n * 1e6:6.3f} us/sample "
              f"-> 24 h at 100 Hz in {s / n * 8.64e6:5.2f} s")

    q_all = sched.rot_vehicle_imu(t[1:])
    chunk = 131_072
    for label, frame, src in (("block, gimbal function (batch)", "block", "fn"),
                              ("block, gimbal array (node)", "block", "array"),
                              ("vehicle frame, gimbal array", "vehicle", "array")):
        c = InsConfig(nav_frame=frame)

        def run():
            nav = Navigator(site, c)
            for k0 in range(0, n, chunk):
                k1 = min(n, k0 + chunk)
                g = sched.rot_vehicle_imu if src == "fn" else q_all[k0:k1]
                nav.update(t[k0:k1 + 1], dth[k0:k1], dv[k0:k1], g)
        s = best_of(run, 2)
        print(f"  Navigator, {label:<32s}: {s / n * 1e6:6.3f} us/sample")

    # the interpreted reference, in a fresh process (the flag is read at import)
    code = ("import time,numpy as np\n"
            "from rins_common.site import Site\nfrom rins_common.timing import sample_times_ns\n"
            "from rins_kinematics.truth import Truth\nfrom rins_ins.config import InsConfig\n"
            "from rins_ins.strapdown import Strapdown, initial_state\n"
            "from rins_kinematics.schedule import yuan16\n"
            "t=sample_times_ns(100.0,0,20001); d,v=Truth(yuan16(),Site()).increments(t)\n"
            "c=InsConfig(); s=Strapdown(initial_state(Site(),c),c); t0=time.perf_counter()\n"
            "s.update(t,d,v); print((time.perf_counter()-t0)/20000*1e6)\n")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, RINS_NO_JIT="1"),
                         capture_output=True, text=True, check=True).stdout.strip()
    print(f"  interpreted reference (RINS_NO_JIT=1), 20000 samples: {float(out):8.1f} us/sample")

    m = 200_000
    w, f = dth[:m] * RATE_HZ, dv[:m] * RATE_HZ
    g = sched.state(t[1:m + 1])
    qs, om = g.rot_vehicle_imu.tolist(), g.omega_vi_i.tolist()
    ts, ws, fs = t[1:m + 1].tolist(), w.tolist(), f.tolist()

    def pair():
        sync = StreamSync(cfg)
        for i in range(m):
            sync.add_imu(ts[i], ws[i], fs[i])
            sync.add_gimbal(ts[i], qs[i], om[i])
            if i % 10 == 9:
                sync.take()
    s = best_of(pair, 1)
    print(f"  StreamSync pairing (node path, Python), {m} samples: {s / m * 1e6:6.2f} us/sample")


if __name__ == "__main__":
    main()
