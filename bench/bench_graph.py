#!/usr/bin/env python3
"""Node-graph figures: sustained speed at --speed max, IMU-to-INS latency at --speed 1.

Run inside the rins environment (after ``./rins`` has set itself up)::

    source install/setup.bash && .venv/bin/python bench/bench_graph.py [--quick] [--default]
        [--latency-only] [--hops] [--latency-output-hz HZ ...]

Targets (issue 6), on this 2-core machine:

* ``./rins run --speed max`` with the IMU at 100 Hz, recorded: >= 20x real time with
  ``lost_samples = 0`` (speed_x of the summary: simulated s / wall s from the first clock
  step to the last consumption);
* ``--speed 1`` with the IMU at 200 Hz (``ins.output_rate_hz = 200``, so every IMU
  sample produces an INS output): latency from an IMU stamp to the INS output stamped
  with it, p99 <= 5 ms. An observer process on the same ROS domain timestamps the
  arrival of ``/clock = t_k`` (the moment simulated time reaches the stamp) and of
  ``/rins/ins/fix`` stamped ``t_k``; latency = the difference (same observer, same
  clock, its own delay cancels to first order).

``--hops`` splits the latency into its legs as the observer sees them (``/clock`` ->
IMU sample, ``/clock`` -> gimbal sample, the later of the two -> INS fix); the observer
then also takes both sample topics, which loads the machine a little more, so the
headline latency is measured without it.

Where the time goes: the CPU seconds of every process of the run (from /proc, sampled
while it runs) divided by the IMU samples, so the per-sample cost of each node is shown.
``--default`` also times the default ``./rins run`` (no options) end to end.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np

CLI = [sys.executable, "-m", "rins_tools.cli"]
#: Simulated seconds at the start left out of the steady-state latency.
WARMUP_S = 3.0
TICK = os.sysconf("SC_CLK_TCK")


class CpuSampler(threading.Thread):
    """CPU seconds of every process carrying ``RINS_BENCH_TAG=<tag>`` (sampled at 5 Hz;
    the last sample of each process is its total, to within 0.2 s of its end)."""

    def __init__(self, tag: str) -> None:
        super().__init__(daemon=True)
        self.marker = f"RINS_BENCH_TAG={tag}".encode()
        self.cpu: dict[int, tuple[str, float]] = {}
        #: CPU of every process when the INS process was last seen: the graph phase,
        #: without the orchestrator's summary and report plots after it
        self.at_graph_end: dict[int, tuple[str, float]] = {}
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            seen_ins = False
            for d in Path("/proc").iterdir():
                if not d.name.isdigit():
                    continue
                try:
                    if self.marker not in (d / "environ").read_bytes().split(b"\0"):
                        continue
                    fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
                    cpu = (int(fields[11]) + int(fields[12])) / TICK
                    cmd = (d / "cmdline").read_bytes().split(b"\0")
                    self.cpu[int(d.name)] = (_role(cmd), cpu)
                    seen_ins |= self.cpu[int(d.name)][0] == "ins"
                except (OSError, IndexError, ValueError):
                    continue
            if seen_ins:
                self.at_graph_end = dict(self.cpu)
            self.stop.wait(0.2)

    def by_role(self) -> dict[str, float]:
        """CPU seconds per role during the graph phase (start-up included)."""
        out: dict[str, float] = {}
        for role, cpu in (self.at_graph_end or self.cpu).values():
            out[role] = out.get(role, 0.0) + cpu
        return out


#: Scenario keys added to the latency runs (--set).
EXTRA_SETS: list[str] = []


def _role(cmd: list[bytes]) -> str:
    text = b" ".join(cmd).decode(errors="replace")
    for exe, role in (("turntable_node", "turntable"), ("imu_sim_node", "imu_sim"),
                      ("emulated_ins", "ins"), ("recorder", "recorder"),
                      ("rins_tools.cli", "orchestrator")):
        if exe in text:
            return role
    return "other"


def _env(tag: str, domain: int | None = None) -> dict[str, str]:
    env = dict(os.environ, RINS_BENCH_TAG=tag)
    if domain is None:
        env.pop("ROS_DOMAIN_ID", None)
    else:
        env["ROS_DOMAIN_ID"] = str(domain)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def speed_case(duration: str, rate: float) -> dict:
    """``--speed max`` recorded; the summary's speed_x and lost_samples, CPU per node."""
    tag = uuid.uuid4().hex
    with tempfile.TemporaryDirectory(prefix="rins-bench-") as tmp:
        js = Path(tmp) / "s.json"
        sampler = CpuSampler(tag)
        sampler.start()
        t0 = time.monotonic()
        proc = subprocess.run([*CLI, "run", "--duration", duration, "--set",
                               f"imu.rate_hz={rate:g}", "--speed", "max", "--bag",
                               str(Path(tmp) / "bag"), "--json", str(js)],
                              env=_env(tag), capture_output=True, text=True)
        total = time.monotonic() - t0
        sampler.stop.set()
        sampler.join()
        if proc.returncode != 0:
            raise SystemExit(f"run failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
        s = json.loads(js.read_text())
    n = s["samples"]["imu"]
    cpu = sampler.by_role()
    return {"duration": duration, "imu_rate_hz": rate, "speed_x": s["speed_x"],
            "wall_s": s["wall_s"], "total_wall_s": total, "lost_samples": s["lost_samples"],
            "samples": n, "cpu_s": cpu,
            "cpu_us_per_sample": {k: v / n * 1e6 for k, v in cpu.items()}}


OBSERVER = r"""
import json, signal, sys, time
import rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, NavSatFix
from rins_msgs.msg import GimbalState
from rclpy.experimental import EventsExecutor
stop = []
signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node("latency_observer")
clock_at, out_at, imu_at, gim_at = {}, {}, {}, {}
NS = 1_000_000_000
def on_clock(m):
    t = m.clock.sec * NS + m.clock.nanosec
    clock_at.setdefault(t, time.perf_counter_ns())
def on_fix(m):
    out_at.setdefault(m.header.stamp.sec * NS + m.header.stamp.nanosec, time.perf_counter_ns())
def on_imu(m):
    imu_at.setdefault(m.header.stamp.sec * NS + m.header.stamp.nanosec, time.perf_counter_ns())
def on_gimbal(m):
    gim_at.setdefault(m.header.stamp.sec * NS + m.header.stamp.nanosec, time.perf_counter_ns())
q = lambda d: QoSProfile(depth=d, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
node.create_subscription(Clock, "/clock", on_clock, q(100))
node.create_subscription(NavSatFix, "/rins/ins/fix", on_fix, q(5000))
if sys.argv[4] == "hops":
    node.create_subscription(Imu, "/rins/imu/data_raw", on_imu, q(5000))
    node.create_subscription(GimbalState, "/rins/gimbal/state", on_gimbal, q(5000))
ex = EventsExecutor()
ex.add_node(node)
print("READY", flush=True)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and not stop and len(out_at) < int(sys.argv[3]):
    ex.spin_once(timeout_sec=0.05)
json.dump({"clock": list(clock_at.items()), "out": list(out_at.items()),
           "imu": list(imu_at.items()), "gimbal": list(gim_at.items())}, open(sys.argv[2], "w"))
"""


def latency_case(duration_s: float, rate: float, output_hz: float, hops: bool = False) -> dict:
    """``--speed 1``, IMU at ``rate``, INS outputs at ``output_hz`` (each output stamped
    with the IMU sample that produced it): IMU stamp -> INS output latency. ``hops``: the
    observer also takes the IMU and gimbal samples (one more subscriber on each, so a
    little more load) and the latency is split into its legs."""
    from rins_common.domain import acquire_domain, release_domain

    tag = uuid.uuid4().hex
    domain, lock = acquire_domain()
    try:
        with tempfile.TemporaryDirectory(prefix="rins-bench-") as tmp:
            obs_out = Path(tmp) / "obs.json"
            script = Path(tmp) / "observer.py"
            script.write_text(OBSERVER)
            obs = subprocess.Popen([sys.executable, str(script), str(duration_s + 120),
                                    str(obs_out), str(int(duration_s * output_hz)),
                                    "hops" if hops else "-"],
                                   env=_env(tag, domain),
                                   stdout=subprocess.PIPE, text=True)
            assert obs.stdout.readline().strip() == "READY"
            sampler = CpuSampler(tag)
            sampler.start()
            proc = subprocess.run([*CLI, "run", "--duration", f"{duration_s:g}s",
                                   "--set", f"imu.rate_hz={rate:g}",
                                   "--set", f"ins.output_rate_hz={output_hz:g}", "--speed", "1",
                                   *[a for kv in EXTRA_SETS for a in ("--set", kv)],
                                   "--bag", str(Path(tmp) / "bag")],
                                  env=_env(tag, domain), capture_output=True, text=True)
            sampler.stop.set()
            sampler.join()
            obs.terminate()
            obs.wait(timeout=30)
            if proc.returncode != 0:
                raise SystemExit(f"run failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
            if not obs_out.exists():
                raise SystemExit("the observer wrote nothing")
            d = json.loads(obs_out.read_text())
    finally:
        release_domain(lock)
    if os.environ.get("RINS_BENCH_DUMP"):
        Path(os.environ["RINS_BENCH_DUMP"]).write_text(json.dumps(d))
    clock_at = dict((int(t), w) for t, w in d["clock"])
    # the moment simulated time passed t: the first /clock >= t (a paced clock that wakes
    # late jumps to the newest due stamp, so a stamp need not have a clock of its own)
    c_t = np.array(sorted(clock_at), dtype=np.int64)
    c_w = np.array([clock_at[t] for t in c_t], dtype=np.int64)
    c_w = np.minimum.accumulate(c_w[::-1])[::-1]   # first arrival at or after t
    released = {}
    for t, _w in d["out"]:
        i = int(np.searchsorted(c_t, int(t)))
        if i < len(c_t):
            released[int(t)] = int(c_w[i])
    pairs = [(int(t), (w - released[int(t)]) / 1e6) for t, w in d["out"] if int(t) in released]
    lat = np.array([x for _t, x in pairs])
    # steady state: without the first WARMUP_S of simulated time (the nodes' compiled
    # kernels are built on their first call, which stalls the first outputs)
    steady = np.array([x for t, x in pairs if t >= WARMUP_S * 1e9])
    # the paced schedule itself: wall of /clock t_k against the ideal w0 + t_k
    ts = np.array(sorted(clock_at))
    ws = np.array([clock_at[t] for t in ts], dtype=float)
    offset = ws - ts
    jitter = (offset - np.min(offset)) / 1e6
    cpu = sampler.by_role()
    n = int(duration_s * output_hz)
    legs = {}
    if hops:
        imu_at = dict((int(t), w) for t, w in d["imu"])
        gim_at = dict((int(t), w) for t, w in d["gimbal"])
        rows = [(clock_at[t], imu_at[t], gim_at[t], w) for t, w in
                ((int(t), w) for t, w in d["out"])
                if t >= WARMUP_S * 1e9 and t in clock_at and t in imu_at and t in gim_at]
        c, i, g, f = (np.array(x, dtype=float) for x in zip(*rows))
        for name, x in (("clock_to_imu", i - c), ("clock_to_gimbal", g - c),
                        ("inputs_to_fix", f - np.maximum(i, g))):
            legs[name] = {"p50": float(np.percentile(x, 50) / 1e6),
                          "p99": float(np.percentile(x, 99) / 1e6)}
    return {"legs_ms": legs,"duration_s": duration_s, "imu_rate_hz": rate, "output_rate_hz": output_hz,
            "outputs_matched": int(lat.size),
            "outputs_expected": n, "latency_ms": {
                "p50": float(np.percentile(lat, 50)), "p90": float(np.percentile(lat, 90)),
                "p99": float(np.percentile(lat, 99)), "max": float(np.max(lat))},
            "steady_latency_ms": {
                "p50": float(np.percentile(steady, 50)), "p90": float(np.percentile(steady, 90)),
                "p99": float(np.percentile(steady, 99)), "max": float(np.max(steady))},
            "clock_schedule_lag_ms": {"p50": float(np.percentile(jitter, 50)),
                                      "p99": float(np.percentile(jitter, 99))},
            "cpu_s": cpu, "cpu_pct_of_wall": {k: 100 * v / duration_s for k, v in cpu.items()}}


def default_case() -> dict:
    """The default ``./rins run`` (no options) end to end, as a user starts it."""
    root = Path(os.environ.get("RINS_ROOT", Path(__file__).resolve().parents[1]))
    with tempfile.TemporaryDirectory(prefix="rins-bench-") as tmp:
        js = Path(tmp) / "s.json"
        t0 = time.monotonic()
        proc = subprocess.run([str(root / "rins"), "run", "--bag", str(Path(tmp) / "bag"),
                               "--json", str(js)], env=_env(uuid.uuid4().hex),
                              capture_output=True, text=True)
        total = time.monotonic() - t0
        if proc.returncode != 0:
            raise SystemExit(f"default run failed:\n{proc.stderr[-3000:]}")
        s = json.loads(js.read_text())
    return {"total_wall_s": total, "graph_wall_s": s["wall_s"], "speed_x": s["speed_x"],
            "duration_s": s["duration_s"], "imu_rate_hz": s["imu_rate_hz"],
            "lost_samples": s["lost_samples"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (10 min / 30 s)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="extra scenario key for the latency runs (e.g. turntable.tf_rate_hz=0)")
    ap.add_argument("--default", action="store_true", help="also time the default ./rins run")
    ap.add_argument("--latency-only", action="store_true", help="skip the speed run")
    ap.add_argument("--hops", action="store_true",
                    help="split the latency into its legs (the observer takes the IMU and "
                         "gimbal topics too)")
    ap.add_argument("--latency-output-hz", type=float, nargs="+", default=[20.0, 200.0],
                    help="INS output rates of the latency runs (default: 20 and 200 Hz)")
    args = ap.parse_args()
    EXTRA_SETS.extend(args.sets)
    sp = None if args.latency_only else speed_case("600s" if args.quick else "1800s", 100.0)
    if sp is not None:
        print(f"speed   --speed max, IMU 100 Hz, {sp['duration']} recorded: "
              f"speed_x = {sp['speed_x']:.1f} (target >= 20), "
              f"lost_samples = {sp['lost_samples']}, "
              f"graph wall {sp['wall_s']:.1f} s, total {sp['total_wall_s']:.1f} s")
        print("        CPU per IMU sample [us]: " + ", ".join(
            f"{k} {v:.0f}" for k, v in sorted(sp["cpu_us_per_sample"].items(),
                                               key=lambda kv: -kv[1])))
    la = {}
    for out_hz in args.latency_output_hz:
        r = latency_case(30.0 if args.quick else 60.0, 200.0, out_hz, args.hops)
        la[f"{out_hz:g}"] = r
        L, S = r["latency_ms"], r["steady_latency_ms"]
        print(f"latency --speed 1, IMU 200 Hz, INS outputs at {out_hz:g} Hz, "
              f"{r['duration_s']:g} s: p50 {L['p50']:.2f} ms, p90 {L['p90']:.2f} ms, "
              f"p99 {L['p99']:.2f} ms (target <= 5), max {L['max']:.1f} ms; "
              f"{r['outputs_matched']}/{r['outputs_expected']} outputs")
        print(f"        after the first {WARMUP_S:g} s (steady state): p50 {S['p50']:.2f} ms, "
              f"p90 {S['p90']:.2f} ms, p99 {S['p99']:.2f} ms, max {S['max']:.1f} ms")
        for leg, v in r["legs_ms"].items():
            print(f"        {leg.replace('_', ' ')}: p50 {v['p50']:.2f} ms, p99 {v['p99']:.2f} ms")
        print(f"        /clock lag behind its schedule: p50 "
              f"{r['clock_schedule_lag_ms']['p50']:.2f} ms, p99 "
              f"{r['clock_schedule_lag_ms']['p99']:.2f} ms; CPU % of wall: " + ", ".join(
                  f"{k} {v:.0f}" for k, v in sorted(r["cpu_pct_of_wall"].items(),
                                                     key=lambda kv: -kv[1])))
    result = {"speed": sp, "latency": la}
    if args.default:
        de = default_case()
        result["default"] = de
        print(f"default ./rins run: {de['duration_s']:g} s at {de['imu_rate_hz']:g} Hz in "
              f"{de['total_wall_s']:.1f} s wall end to end (graph {de['graph_wall_s']:.1f} s, "
              f"{de['speed_x']:.1f}x; target < 180 s), lost {de['lost_samples']}")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
