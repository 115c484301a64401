"""The batch engine: the graph's physics in one process, for days and weeks (ROS-free core).

``./rins batch`` runs exactly the code paths of the three nodes, chunk by chunk, with
no middleware in between::

    schedule (rins_turntable)  ->  Truth.increments, ImuModel.measure (rins_imu_sim)
        -> the /rins/imu/data_raw wire form (interval means, back to increments)
        -> encoder readings of the gimbal (rins_turntable.encoder)
        -> Navigator.update (rins_ins; compiled strapdown kernel)
        -> errors against truth at the output stamps (rins_ins.outputs)

Each chunk is vectorised (truth, errors, noise, un-rotation); only the strapdown
recursion is sequential, and it is compiled. The moored truth and exact encoders' readings
repeat with the schedule's cycle when the sample grid does: they are computed for one
cycle (:meth:`Truth.cache_cycle`, :class:`CycleStamps`) and read back, bit for bit, for
every later one. Memory is bounded by the chunk size
whatever the duration; results do not depend on the chunk size (every sequential
state is carried, every noise source has its own generator).
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from rins_common.jit import njit
from rins_common.rotation import IDENTITY, quat_mul
from rins_common.timing import sample_counts, sample_index, sample_times_ns
from rins_common.units import NS
from rins_imu_sim.height_reference import HeightReference
from rins_imu_sim.model import ImuModel
from rins_ins.navigator import Navigator, NavSolution, gimbal_rotations_of
from rins_ins.outputs import TruthSample, nav_errors
from rins_ins.strapdown import NavState
from rins_kinematics.installation import rot_vehicle_imu_zero
from rins_kinematics.schedule import GimbalSample
from rins_kinematics.servo import start_rotation
from rins_kinematics.size_effect import size_effect_truth
from rins_kinematics.truth import CycleStamps, truth_state, vehicle_truth_state
from rins_kinematics.vehicle import Vehicle

from .scenario import Scenario

#: NavError columns a batch run keeps in memory (summary, plots, tests).
KEEP_COLUMNS: tuple[str, ...] = ("lat_error_m", "lon_error_m", "height_error_m",
                                 "radial_error_m", "heading_error_rad", "velocity_error_enu")

#: Default number of IMU samples per chunk: large enough that the Python overhead per
#: chunk vanishes, small enough for a few tens of MB of working arrays.
DEFAULT_CHUNK = 1 << 17


def wire_increments(t_ns: NDArray, dtheta: NDArray, dv: NDArray, in_place: bool = False
                    ) -> tuple[NDArray, NDArray]:
    """Increments after the trip through ``sensor_msgs/Imu`` (interval means and back).

    The IMU node publishes ``dtheta / dt`` and ``dv / dt``; the INS multiplies by the
    ``dt`` of consecutive stamps. Doing the same here keeps batch and graph equal to
    the last bit, not merely to rounding. ``t_ns`` (N+1,) int64, ``dtheta`` [rad] and
    ``dv`` [m/s] (N, 3); with ``in_place`` the two float64 C-contiguous arrays are
    overwritten and returned (no temporaries), else new arrays are returned.
    """
    t = np.ascontiguousarray(t_ns, dtype=np.int64)
    if in_place:
        dth_w, dv_w = dtheta, dv
    else:
        dth_w = np.array(dtheta, dtype=float, order="C")
        dv_w = np.array(dv, dtype=float, order="C")
    _wire_round_trip(t, dth_w, dv_w)
    return dth_w, dv_w


@njit
def _wire_round_trip(t_ns: NDArray, dtheta: NDArray, dv: NDArray) -> None:
    """``x = (x / dt) * dt`` row by row, ``dt = (t[k+1] - t[k]) / NS`` [s], in place: the
    operations of the IMU node and the INS, in their order (so their rounding)."""
    for k in range(dtheta.shape[0]):
        dt = (t_ns[k + 1] - t_ns[k]) / NS
        for i in range(3):
            dtheta[k, i] = (dtheta[k, i] / dt) * dt
            dv[k, i] = (dv[k, i] / dt) * dt


@dataclass
class NavErrors:
    """The NavError fields at M output stamps as columns (what the graph publishes).

    ``fields`` holds the arrays of :func:`rins_ins.outputs.nav_errors`; ``status`` and
    the counters are those of a clean stream (the batch path has no faulty input).
    """

    t_ns: NDArray
    fields: dict[str, NDArray]
    imu_samples: NDArray

    def __getattr__(self, name: str) -> NDArray:
        try:
            return self.__dict__["fields"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def status(self) -> NDArray:
        return np.zeros(len(self.t_ns), dtype=np.int64)

    @property
    def gimbal_missing(self) -> NDArray:
        return np.zeros(len(self.t_ns), dtype=np.int64)

    def select(self, keys: tuple[str, ...]) -> NavErrors:
        """The same stamps with only the columns ``keys``."""
        return NavErrors(self.t_ns, {k: self.fields[k] for k in keys}, self.imu_samples)

    @classmethod
    def concatenate(cls, parts: list[NavErrors]) -> NavErrors:
        if not parts:
            return cls(np.zeros(0, dtype=np.int64), {}, np.zeros(0, dtype=np.int64))
        keys = parts[0].fields.keys()
        return cls(np.concatenate([p.t_ns for p in parts]),
                   {k: np.concatenate([p.fields[k] for p in parts]) for k in keys},
                   np.concatenate([p.imu_samples for p in parts]))


def errors_against_truth(sol: NavSolution, site, rate_hz: float,
                         vehicle: Vehicle | None = None) -> NavErrors:
    """NavError columns of a solution against the truth at its stamps (the moored site, or
    the moving ``vehicle``)."""
    tr = truth_state(site, sol.t_ns) if vehicle is None else vehicle_truth_state(vehicle, sol.t_ns)
    fields = nav_errors(sol.lat_rad, sol.lon_rad, sol.height_m, sol.vel_n, sol.rot_n_vehicle,
                        TruthSample(tr.lat_rad, tr.lon_rad, tr.height_m, tr.vel_n,
                                    tr.rot_n_vehicle))
    counts = sample_counts(rate_hz, sol.t_ns)
    return NavErrors(sol.t_ns, fields, counts)


@dataclass
class Chunk:
    """What one chunk produced: the vehicle solution and its errors at the output stamps."""

    solution: NavSolution
    errors: NavErrors
    gimbal: GimbalSample      # encoder readings at the output stamps
    k0: int
    k1: int


@dataclass
class BatchResult:
    """Errors at every output stamp of a batch run plus counts (arrays of length M)."""

    scenario: Scenario
    t_ns: NDArray
    errors: NavErrors
    imu_samples: int
    gimbal_samples: int
    wall_s: float
    chunks: int = 0
    extra: dict = field(default_factory=dict)


class BatchEngine:
    """Turntable, IMU and INS cores in one process, stepped chunk by chunk.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    chunk_samples : int
        IMU samples per chunk (any value gives the same numbers, see the tests).
    """

    def __init__(self, scenario: Scenario, chunk_samples: int = DEFAULT_CHUNK):
        if chunk_samples < 1:
            raise ValueError(f"chunk_samples must be >= 1, got {chunk_samples}")
        self.scenario = scenario
        self.chunk_samples = int(chunk_samples)
        self.rate_hz = scenario.imu.rate_hz
        self.schedule = scenario.turntable.schedule()
        # what the joints really follow (turntable.servo.*; the command when zero): the
        # truth and the encoders use it
        self.joint_schedule = scenario.turntable.joint_schedule()
        # where the joints start (a servo's settling offsets; else gimbal zero): the INS's
        # gimbal attitude at t = 0 (rins_kinematics.servo.start_rotation)
        q0 = start_rotation(self.joint_schedule)
        self.gimbal0 = IDENTITY if q0 is None else q0
        # what the IMU block really follows: the joints' schedule in the real gimbal geometry
        # (turntable.geometry.*, imu.mounting_misalignment_arcsec); every truth uses it
        self.block_schedule = scenario.turntable.block_schedule(
            scenario.imu.mounting_misalignment_arcsec, self.joint_schedule)
        self.encoder = scenario.turntable.encoder_model()
        # exact encoders report the schedule's attitude, periodic: one cycle, tabulated
        self._gimbal_table = CycleStamps.build(self.joint_schedule.cycle_ns, self.rate_hz,
                                               self._read_gimbal) if self.encoder.exact else None
        # and so is the gimbal's rotation over each sample (the INS's turn boundaries)
        self._rotation_table = None if self._gimbal_table is None else CycleStamps.build(
            self.joint_schedule.cycle_ns, self.rate_hz, self._gimbal_rotations_at)
        self.vehicle = Vehicle(scenario.vehicle, scenario.site) if scenario.vehicle.moving \
            else None
        self.imu = ImuModel(scenario.imu)
        if self.vehicle is None:
            self.truth = size_effect_truth(self.block_schedule, scenario.site,
                                           scenario.imu.lever_arm_m,
                                           scenario.imu.accel.size_effect_m)
            self.truth.cache_cycle(self.rate_hz)    # periodic truth: one cycle, tabulated
            self.nav = Navigator(scenario.site, scenario.ins, rot_vehicle_imu0=self.gimbal0,
                                 vehicle0=self._true_start(None))
        else:
            self.truth = size_effect_truth(self.block_schedule, scenario.site,
                                           scenario.imu.lever_arm_m,
                                           scenario.imu.accel.size_effect_m, self.vehicle)
            v0 = self.vehicle.state(np.zeros(1, dtype=np.int64))
            self.nav = Navigator(scenario.site, scenario.ins, rot_vehicle_imu0=self.gimbal0,
                                 vehicle0=self._true_start(NavState(
                t_ns=0, lat_rad=float(v0.lat_rad[0]), lon_rad=float(v0.lon_rad[0]),
                height_m=float(v0.height_m[0]), vel_n=v0.vel_n[0],
                rot_n_b=v0.rot_n_vehicle[0])))
        self.n_samples = sample_index(self.rate_hz, int(round(scenario.duration_s * NS)))
        self.k = 0
        # the external height reference (ins.height_reference: external), one per sample
        self.height_reference = HeightReference(scenario.ins.height_reference_noise_m,
                                                scenario.imu.seed) \
            if scenario.ins.external_height else None

    def _true_start(self, vehicle0: NavState | None) -> NavState | None:
        """The INS's true initial state (``ins.alignment: truth``, a perfect alignment of the
        navigated block): the vehicle's ``vehicle0`` (None: the site at rest) with the block
        where the real gimbal geometry puts it at gimbal zero,
        ``rot_n_vehicle installation.rot_vehicle_imu_zero``; ``vehicle0`` itself with the
        nominal geometry."""
        sc = self.scenario
        inst = sc.turntable.installation(sc.imu.mounting_misalignment_arcsec)
        if inst.nominal:
            return vehicle0
        site = sc.site
        v0 = vehicle0 or NavState(t_ns=0, lat_rad=site.lat_rad, lon_rad=site.lon_rad,
                                  height_m=site.height_m, vel_n=np.zeros(3),
                                  rot_n_b=np.asarray(site.rot_n_vehicle, dtype=float))
        return replace(v0, rot_n_b=quat_mul(v0.rot_n_b, rot_vehicle_imu_zero(inst)))

    def height_reading(self, t_ns: NDArray) -> NDArray | None:
        """The external height reference's readings at ``t_ns`` (N,) [m], in stamp order
        (None without ``ins.height_reference: external``)."""
        if self.height_reference is None:
            return None
        h = self.scenario.site.height_m + (0.0 if self.vehicle is None else
                                           self.vehicle.heave_m(t_ns / NS))
        return self.height_reference.measure(np.broadcast_to(h, t_ns.shape))

    def alignment_summary(self) -> dict | None:
        """The summary's ``alignment`` entry (:func:`rins_tools.summary.alignment_block`)
        once the INS has aligned itself; None with ``ins.alignment: truth``."""
        report = self.alignment_report()
        if report is None:
            return None
        from .summary import alignment_block
        return alignment_block(report)

    def alignment_report(self):
        """The INS's :class:`rins_ins.alignment.AlignmentReport` against the truth once it
        has aligned itself (what ``/rins/ins/alignment`` carries); None before, or with
        ``ins.alignment: truth``."""
        result = self.nav.alignment
        if result is None:
            return None
        t = np.array([result.t_ns], dtype=np.int64)
        tr = truth_state(self.scenario.site, t) if self.vehicle is None \
            else vehicle_truth_state(self.vehicle, t)
        return self.nav.alignment_report(tr.rot_n_vehicle[0])

    def gimbal_reading(self, t_ns: NDArray) -> NDArray:
        """``rot_vehicle_imu`` reported by the encoders at ``t_ns``, (N, 4)."""
        q = None if self._gimbal_table is None else self._gimbal_table.lookup(t_ns)
        return self._read_gimbal(t_ns) if q is None else q

    def gimbal_rotations(self, t_ns: NDArray) -> NDArray | None:
        """The gimbal's rotation over each interval of ``t_ns`` (N+1,) as the INS forms it
        from the readings (:func:`rins_ins.navigator.gimbal_rotations_of`), (N, 3), from
        the one-cycle table; None without one (the INS then forms it itself)."""
        return None if self._rotation_table is None else self._rotation_table.lookup(t_ns[1:])

    def _gimbal_rotations_at(self, t_ns: NDArray) -> NDArray:
        """:func:`rins_ins.navigator.gimbal_rotations_of` over the intervals ending at the
        consecutive sample stamps ``t_ns`` (M,), from the stamp before the first."""
        k0 = sample_index(self.rate_hz, int(t_ns[0]))
        q = self.gimbal_reading(np.concatenate([sample_times_ns(self.rate_hz, k0 - 1, k0), t_ns]))
        return gimbal_rotations_of(np.ascontiguousarray(q[0]), np.ascontiguousarray(q[1:]))

    def _read_gimbal(self, t_ns: NDArray) -> NDArray:
        return self.encoder.read(self.joint_schedule, t_ns).rot_vehicle_imu

    def chunks(self) -> Iterator[Chunk]:
        """Run to the end of the scenario, yielding each chunk's outputs."""
        while self.k < self.n_samples:
            k0 = self.k
            k1 = min(k0 + self.chunk_samples, self.n_samples)
            t = sample_times_ns(self.rate_hz, k0, k1 + 1)       # N+1 interval boundaries
            dth_true, dv_true = self.truth.increments(t)
            dth_meas, dv_meas, _ = self.imu.measure(t, dth_true, dv_true, temperature=False)
            dth, dv = wire_increments(t, dth_meas, dv_meas, in_place=True)
            sol = self.nav.update(t, dth, dv, self.gimbal_reading, self.height_reading(t[1:]),
                                  gimbal_rotations=self.gimbal_rotations)
            errs = errors_against_truth(sol, self.scenario.site, self.rate_hz, self.vehicle)
            self.k = k1
            yield Chunk(solution=sol, errors=errs, gimbal=self.encoder.read(self.joint_schedule, sol.t_ns),
                        k0=k0, k1=k1)


def simulate(scenario: Scenario, chunk_samples: int = DEFAULT_CHUNK,
             on_chunk: Callable[[Chunk], None] | None = None,
             progress: Callable[[float, float], None] | None = None,
             engine: BatchEngine | None = None,
             keep: tuple[str, ...] = KEEP_COLUMNS) -> BatchResult:
    """Run a scenario in batch; return the errors at every output stamp.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    chunk_samples : int
        IMU samples per chunk.
    on_chunk : callable, optional
        Called with every :class:`Chunk` (e.g. to write a bag).
    progress : callable, optional
        ``progress(simulated_s, total_s)`` after every chunk.
    engine : BatchEngine, optional
        A prepared engine (e.g. to read its IMU error model first); default a new one.
    keep : tuple of str
        NavError columns kept for the whole run (memory grows with the output count only
        by these); the others reach ``on_chunk`` and are dropped.
    """
    wall0 = time.perf_counter()
    engine = engine or BatchEngine(scenario, chunk_samples)
    parts: list[NavErrors] = []
    n_chunks = 0
    for chunk in engine.chunks():
        parts.append(chunk.errors.select(keep))
        n_chunks += 1
        if on_chunk is not None:
            on_chunk(chunk)
        if progress is not None:
            progress(engine.nav.t_ns / NS, scenario.duration_s)
        if len(parts) >= 64:    # fold as we go: the peak stays one copy of the columns
            parts = [NavErrors.concatenate(parts)]
    errors = NavErrors.concatenate(parts)
    alignment = engine.alignment_summary()
    return BatchResult(scenario=scenario, t_ns=errors.t_ns, errors=errors,
                       imu_samples=engine.n_samples, gimbal_samples=engine.n_samples,
                       wall_s=time.perf_counter() - wall0, chunks=n_chunks,
                       extra={} if alignment is None else {"alignment": alignment})


class ProgressBar:
    """A one-line terminal progress bar (only when stderr is a terminal, and only for
    runs longer than a couple of seconds)."""

    def __init__(self, label: str, stream=sys.stderr, delay_s: float = 2.0):
        self.label = label
        self.stream = stream
        self.t0 = time.perf_counter()
        self.delay_s = delay_s
        self.shown = False
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self._last = 0.0

    def __call__(self, done_s: float, total_s: float) -> None:
        now = time.perf_counter()
        wall = now - self.t0
        if not self.tty or wall < self.delay_s or now - self._last < 0.2:
            return
        self._last = now
        frac = min(1.0, done_s / total_s) if total_s > 0 else 1.0
        eta = wall * (1.0 - frac) / frac if frac > 0 else math.inf
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  "
                          f"{done_s / 3600:8.2f} h of {total_s / 3600:.2f} h  "
                          f"{done_s / wall if wall else 0:9.0f}x  ETA {eta:5.0f} s ")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
