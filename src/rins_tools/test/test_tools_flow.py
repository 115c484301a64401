"""The orchestrator's side of the flow control (ROS-free): readiness, the clock bounded by
the window, pacing on the IMU stamps, the end, the poke; plus the session helpers
(--speed, --bag, parameters files)."""
from __future__ import annotations

import os
import signal

import pytest
import yaml

from rins_common import topics as T
from rins_common.errors import UserError
from rins_common.options import from_environ
from rins_common.timing import sample_index, sample_times_ns
from rins_tools import params as P
from rins_tools.graph import flow as F
from rins_tools.graph import session as S
from rins_tools.graph import supervision as SV

NS = 1_000_000_000


def _flow(speed=None, rate=20.0, end_s=10.0, window_s=0.15, consumers=("ins", "recorder")):
    end = int(end_s * NS)
    n = sample_index(rate, end)
    return F.FlowControl(end_ns=end, imu_rate_hz=rate,
                         last_imu_ns=int(sample_times_ns(rate, n, n + 1)[0]),
                         window_ns=int(window_s * NS), speed=speed,
                         producers={"turntable": len(consumers), "imu_sim": len(consumers)},
                         consumers=list(consumers))


def test_ready_needs_every_consumer_and_matched_producers():
    f = _flow()
    assert set(f.missing_ready()) == {"turntable", "imu_sim", "ins", "recorder"}
    f.on_ack("turntable", -1, 1, 0.0)  # only one of two subscriptions matched yet
    assert "turntable (1/2 subscribers matched)" in f.missing_ready()
    for name, count in (("turntable", 2), ("imu_sim", 3), ("ins", 0), ("recorder", 0)):
        f.on_ack(name, -1, count, 0.0)
    assert f.missing_ready() == []
    f.on_ack("somebody_else", -1, 0, 0.0)  # an unknown node changes nothing
    assert f.missing_ready() == []


def test_window_bounds_the_clock_and_the_end_needs_every_consumer():
    f = _flow(window_s=0.15)
    f.start(0.0)
    assert f.next_clock(0.0) == int(0.15 * NS)  # nothing consumed yet: one window
    f.published(int(0.15 * NS), 0.0)
    assert f.next_clock(0.0) is None
    f.on_ack("ins", int(0.15 * NS), 3, 0.1)
    assert f.next_clock(0.1) is None          # the recorder is still at the start
    f.on_ack("recorder", int(0.10 * NS), 2, 0.1)
    assert f.next_clock(0.1) == int(0.25 * NS)  # slowest (recorder) + window
    f.published(int(0.25 * NS), 0.1)
    f.on_ack("ins", f.end_ns, 200, 1.0)
    f.on_ack("recorder", f.end_ns - 1, 200, 1.0)
    assert f.next_clock(1.0) == f.end_ns      # may jump to the end once allowed
    f.published(f.end_ns, 1.0)
    assert not f.done()  # recorder has not acknowledged the last stamp
    f.on_ack("recorder", f.end_ns, 200, 1.1)
    assert f.done()


def test_acks_never_go_backwards():
    f = _flow()
    f.on_ack("ins", 5 * NS, 100, 0.0)
    f.on_ack("ins", 3 * NS, 60, 0.0)  # a stale ack delivered late
    assert f.acked["ins"] == (5 * NS, 100)


def test_paced_clock_follows_the_wall_on_the_imu_stamps():
    f = _flow(speed=2.0, rate=20.0, window_s=10.0)
    f.start(100.0)
    for ack in ("ins", "recorder"):
        f.on_ack(ack, 0, 0, 100.0)
    # 1.26 s wall at 2x = 2.52 s simulated: the last stamp <= that is t_50 = 2.5 s
    assert f.next_clock(101.26) == int(2.5 * NS)
    f.published(int(2.5 * NS), 101.26)
    # the next step is due when t_51 = 2.55 s is reached: 1.275 s after the start
    assert f.wake_in(101.26) == pytest.approx(min(F.POKE_S, 0.015), abs=1e-9)
    assert f.next_clock(101.27) is None
    assert f.next_clock(101.2751) == int(2.55 * NS)


def test_paced_steps_are_coarser_when_they_would_come_too_fast():
    # 200 Hz at 20x: a sample every 0.25 ms of wall time; steps come at least 4 ms apart
    f = _flow(speed=20.0, rate=200.0)
    assert f.tick_samples == 16
    assert _flow(speed=1.0, rate=200.0).tick_samples == 1  # latency: one step per sample


def test_flow_window_stays_below_the_ins_sync_timeout():
    # the INS gives up on a gimbal partner once it has seen a time sync_timeout_s past
    # the sample: the clock may never lead the INS's acknowledged stamp by that much
    assert F.flow_window_ns(0.2, 20.0) == int(0.15 * NS)
    assert F.flow_window_ns(0.2, 100.0) == int(0.19 * NS)
    assert F.flow_window_ns(5.0, 100.0) == int((T.FLOW_WINDOW_S - 0.01) * NS)
    assert F.flow_window_ns(0.001, 100.0) == int(0.01 * NS)  # never below one sample


def _simulate(f: F.FlowControl, rate: float, ack_every: int, timeout_ns: int):
    """Drive ``f`` against consumers that consume everything a clock step released,
    ack every ``ack_every`` samples and on every /clock (after the data in the
    re-sent case only), and check the window invariant the INS relies on."""
    wall = 0.0
    f.start(wall)
    consumed = {c: 0 for c in f.consumers}
    steps = pokes = 0
    worst_lead = 0
    while not f.done():
        wall += 0.001
        c = f.next_clock(wall)
        poke = False
        if c is not None:
            f.published(c, wall)
            steps += 1
            # the /clock arrives before the samples it releases: its ack reports nothing new
            for name in f.consumers:
                f.on_ack(name, int(sample_times_ns(rate, consumed[name], consumed[name] + 1)[0])
                         if consumed[name] else -1, consumed[name], wall)
        elif f.should_poke(wall):
            poke = True
            pokes += 1
        k_rel = sample_index(rate, f.clock_ns)
        for name in f.consumers:
            if poke or k_rel - consumed[name] >= ack_every:
                worst_lead = max(worst_lead, f.clock_ns - int(
                    sample_times_ns(rate, consumed[name] + 1, consumed[name] + 2)[0]))
                consumed[name] = k_rel if poke else consumed[name] + ack_every * (
                    (k_rel - consumed[name]) // ack_every)
                f.on_ack(name, int(sample_times_ns(rate, consumed[name], consumed[name] + 1)[0]),
                         consumed[name], wall)
        assert wall < 1e4, "did not finish"
    assert worst_lead < timeout_ns
    return steps, pokes


@pytest.mark.parametrize("rate", [20.0, 100.0, 400.0])
def test_protocol_terminates_and_keeps_the_lead_below_the_sync_timeout(rate):
    timeout_ns = int(0.2 * NS)
    f = _flow(rate=rate, end_s=20.0, window_s=F.flow_window_ns(0.2, rate) / NS)
    steps, pokes = _simulate(f, rate, T.ACK_EVERY_SAMPLES, timeout_ns)
    assert f.clock_ns == f.end_ns and steps > 0
    # a window smaller than ACK_EVERY_SAMPLES samples (20 Hz) only moves with pokes;
    # at higher rates the consumers' own acks keep it going
    assert (pokes > 0) == (F.flow_window_ns(0.2, rate) < T.ACK_EVERY_SAMPLES * NS / rate)


def test_released_samples_follow_the_clock():
    f = _flow(rate=20.0)
    assert f.released_samples() == 0 and f.released_last_imu_ns() == -1
    f.published(int(1.02 * NS), 0.0)
    assert f.released_samples() == 20 and f.released_last_imu_ns() == NS


@pytest.mark.parametrize("text, expected", [("max", None), ("MAX", None), ("1", 1.0),
                                            ("2.5", 2.5), (None, "default")])
def test_parse_speed(text, expected):
    got = S.parse_speed(text, "default")  # type: ignore[arg-type]
    assert got == expected


@pytest.mark.parametrize("text", ["0", "-1", "fast", "nan", "inf", ""])
def test_bad_speed_is_a_user_error(text):
    with pytest.raises(UserError, match="--speed"):
        S.parse_speed(text)


def test_bag_directories(tmp_path, monkeypatch):
    monkeypatch.setenv("RINS_ROOT", str(tmp_path))
    root = S.repo_root(from_environ(os.environ))
    a = S.resolve_bag_dir(None, "quickstart", root)
    assert a.parent == tmp_path / "bags" and a.name.startswith("quickstart-")
    a.mkdir(parents=True)
    b = S.default_bag_dir("quickstart", root)
    assert b != a and not b.exists()  # same second: a suffix, never the same directory
    with pytest.raises(UserError, match="already exists"):
        S.resolve_bag_dir(str(a), "quickstart", root)


def test_domain_from_the_environment(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert S.pick_domain(from_environ(os.environ)) == (42, None, False)
    monkeypatch.setenv("ROS_DOMAIN_ID", "x")
    with pytest.raises(UserError, match="ROS_DOMAIN_ID"):
        S.pick_domain(from_environ(os.environ))


def test_describe_exit():
    assert SV.describe_exit(1) == "exit status 1"
    assert SV.describe_exit(-signal.SIGKILL) == "killed by SIGKILL"


def test_parameters_files_give_each_node_its_keys(tmp_path):
    from rins_tools.scenario import load_scenario

    scn = load_scenario("quickstart", ["imu.gyro.bias_deg_h=[0.01,0,0]",
                                       "ins.output_rate_hz=2", "imu.rate_hz=20"])
    paths = P.write_params_files(scn.values, tmp_path)
    params = {role: yaml.safe_load(p.read_text())["/**"]["ros__parameters"]
              for role, p in paths.items()}
    tt, imu, ins = params["turntable"], params["imu"], params["ins"]
    assert tt["turntable"]["sequence"] == "yuan16" and tt["rate_hz"] == 20.0
    assert set(tt) == {"turntable", "rate_hz", "use_sim_time"}
    assert imu["rate_hz"] == 20.0 and imu["gyro"]["bias_deg_h"] == [0.01, 0.0, 0.0]
    assert imu["gyro"]["misalignment_arcsec"]["xz"] == 5.0
    assert imu["output_rate_hz"] == 2.0 and imu["site"]["latitude_deg"] == 36.0
    assert imu["turntable"] == tt["turntable"]  # one motion for both nodes
    assert ins["output_rate_hz"] == 2.0 and "gyro" not in ins and "site" in ins
    assert all(p["use_sim_time"] is True for p in params.values())


@pytest.mark.parametrize("rate", [20.0, 100.0, 200.0, 3.0, 7.5, 1000.0 / 3.0])
def test_integer_grid_equals_rins_common_timing(rate):
    f = _flow(rate=rate)
    for k in (0, 1, 2, 3, 7, 99, 12345, 10**7 + 1):
        assert f._t(k) == int(sample_times_ns(rate, k, k + 1)[0])
        t = f._t(k)
        for dt in (-1, 0, 1):
            if t + dt >= 0:  # the clock is never negative
                assert f._k(t + dt) == sample_index(rate, t + dt)
