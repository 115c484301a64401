"""Schedule YAML: round trip, the example files, rejection of bad schedules, config keys."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from rins_common.errors import UserError
from rins_common.rotation import quat_to_dcm
from rins_common.units import DEG, NS
from rins_kinematics import schedule as S
from rins_turntable.config import SECTION, TurntableConfig

#: the example schedules ship with the schedule code (rins_kinematics/config)
CONFIG_DIR = pathlib.Path(__file__).resolve().parents[2] / "rins_kinematics" / "config"
W_R = 12.0 * DEG


def same_motion(a: S.Schedule, b: S.Schedule) -> None:
    for f in ("start_ns", "end_ns", "step", "phase", "axis_v", "axis_i", "q_turn0", "theta0",
              "rate0", "accel", "joint", "joint_sign", "joints0"):
        assert_array_equal(getattr(a.pieces, f), getattr(b.pieces, f), err_msg=f)
    assert a.cycle_ns == b.cycle_ns


# -- round trip ---------------------------------------------------------------------------
@pytest.mark.parametrize("make", [
    lambda: S.yuan16(), lambda: S.yuan16(rate_deg_s=7.5, stop_s=0.1, accel_deg_s2=3.25),
    lambda: S.load(CONFIG_DIR / "schedule-8step.yaml"),
    lambda: S.Schedule.from_steps("signed", [
        {"axis": "-U", "angle_deg": -90, "rate_deg_s": 9, "stop_s": 0, "label": "a"},
        {"axis": "+E", "angle_deg": 360.0, "rate_deg_s": 36.0, "stop_s": 1.5},
        {"axis": "+U", "angle_deg": 270, "rate_deg_s": 0.1, "stop_s": 2, "accel_deg_s2": 1e-3}],
        description="negative angle, full roll, slow yaw")])
def test_yaml_round_trip(make):
    s = make()
    text = s.to_yaml()
    back = S.loads(text)
    assert back == s
    assert back.steps == s.steps and back.name == s.name and back.description == s.description
    same_motion(back, s)
    assert back.to_yaml() == text


def test_signed_angle_equals_reversed_axis():
    a = S.Schedule.from_steps("a", [{"axis": "+U", "angle_deg": -180, "rate_deg_s": 12,
                                     "stop_s": 1}] * 2)
    b = S.Schedule.from_steps("b", [{"axis": "-U", "angle_deg": 180, "rate_deg_s": 12,
                                     "stop_s": 1}] * 2)
    t = np.arange(0, a.cycle_ns, 10_000_000)
    assert_array_equal(a.state(t).rot_vehicle_imu, b.state(t).rot_vehicle_imu)


def test_labels_default_to_step_numbers():
    s = S.loads("steps:\n - {axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: 1}\n"
                " - {axis: -U, angle_deg: 180, rate_deg_s: 12, stop_s: 1, label: back}\n")
    assert [st.label for st in s.steps] == ["1", "back"]
    assert s.name == "custom"


# -- the example files ----------------------------------------------------------------------
def first_moment_n_x(s: S.Schedule, nodes: int = 24) -> float:
    """(1/T) integral_0^T psi(t) dt with psi(t) = integral_0^t C[n, x]: the mean attitude error
    about n from a unit body-x rate error, = (1/T) integral (T - s) C[n, x](s) ds."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    p = s.pieces
    total = 0.0
    for i in range(len(p.start_ns)):
        dur = (p.end_ns[i] - p.start_ns[i]) / NS
        tau = 0.5 * dur * (x + 1.0)
        c = quat_to_dcm(s.eval_pieces(np.full(nodes, i), tau)[2])[:, 1, 0]
        total += 0.5 * dur * np.sum(w * (s.cycle_s - (p.start_ns[i] / NS + tau)) * c)
    return total / s.cycle_s


def test_examples_are_listed_and_load():
    ex = S.examples()
    assert {"schedule-4step.yaml", "schedule-8step.yaml"} <= set(ex)
    assert all(ex.values())
    four = S.load("schedule-4step.yaml")      # bare name: found among the examples
    assert four.cycle_s == 180.0 and [s.axis for s in four.steps] == list(S.YUAN16_AXES[:4])
    eight = S.load(CONFIG_DIR / "schedule-8step.yaml")
    assert eight.cycle_s == 8 * (30 + 17)       # 17 s turns: 15 s + 12/6 s of ramps
    assert [s.axis for s in eight.steps] == list(S.YUAN16_AXES[:8])


def test_first_moment_8step_vs_16step():
    """The doc's claim: the first half of yuan16 leaves psi_n's cycle mean at 2.5 / w_R (theory:
    psi_n = 0, 2, 4, 2, 0 in units of 1/w_R, integrated piece by piece = 900 / w_R over 360 s),
    the full sequence mirrors it to zero."""
    eight = S.Schedule.from_steps("eight", S.yuan16().steps[:8])
    assert_allclose(first_moment_n_x(eight), 2.5 / W_R, rtol=1e-12)
    assert abs(first_moment_n_x(S.yuan16())) < 1e-11
    assert first_moment_n_x(S.load("schedule-8step.yaml")) > 1.0


# -- rejection ------------------------------------------------------------------------------
STEP = "{axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: 30}"
BACK = "{axis: -U, angle_deg: 180, rate_deg_s: 12, stop_s: 30}"


def doc(first: str, second: str = BACK) -> str:
    return f"name: t\nsteps:\n  - {first}\n  - {second}\n"


@pytest.mark.parametrize("text,expect", [
    (doc("{axis: +U, angle_deg: 180, rate_deg_s: 0, stop_s: 30}"), "steps[0].rate_deg_s: 0"),
    (doc(STEP, "{axis: -U, angle_deg: 180, rate_deg_s: -12, stop_s: 30}"),
     "steps[1].rate_deg_s: -12"),
    (doc("{axis: +U, angle_deg: .nan, rate_deg_s: 12, stop_s: 30}"), "steps[0].angle_deg: nan"),
    (doc("{axis: +U, angle_deg: .inf, rate_deg_s: 12, stop_s: 30}"), "steps[0].angle_deg: inf"),
    (doc("{axis: +U, angle_deg: 0, rate_deg_s: 12, stop_s: 30}"), "steps[0].angle_deg: 0"),
    (doc("{axis: +U, angle_deg: 3960, rate_deg_s: 12, stop_s: 30}"), "steps[0].angle_deg: 3960"),
    (doc("{axis: +U, angle_deg: '180', rate_deg_s: 12, stop_s: 30}"), "steps[0].angle_deg: '180'"),
    (doc("{axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: -1}"), "steps[0].stop_s: -1"),
    (doc("{axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: .nan}"), "steps[0].stop_s: nan"),
    (doc("{axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: 1, accel_deg_s2: 0}"),
     "steps[0].accel_deg_s2: 0"),
    (doc("{axis: +Q, angle_deg: 180, rate_deg_s: 12, stop_s: 30}"), "steps[0].axis: '+Q'"),
    (doc("{axis: U, angle_deg: 180, rate_deg_s: 12, stop_s: 30}"), "steps[0].axis: 'U'"),
    (doc("{axis: +N, angle_deg: 180, rate_deg_s: 12, stop_s: 30}", "{axis: -N, angle_deg: 180, "
         "rate_deg_s: 12, stop_s: 30}"), "steps[0].axis: '+N' cannot be realised"),
    # after a 90 deg roll the inner axis is along -N: +U is then not realisable
    (doc("{axis: +E, angle_deg: 90, rate_deg_s: 12, stop_s: 1}", "{axis: +U, angle_deg: 90, "
         "rate_deg_s: 12, stop_s: 1}"), "steps[1].axis: '+U' cannot be realised"),
    (doc("{angle_deg: 180, rate_deg_s: 12, stop_s: 30}"), "steps[0].axis: missing"),
    (doc("{axis: +U, angle_deg: 180, stop_s: 30}"), "steps[0].rate_deg_s: missing"),
    (doc(STEP, "{axis: -U, angle_deg: 180, rate_deg_s: 12}"), "steps[1].stop_s: missing"),
    (doc("{axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: 30, speed: 3}"),
     "steps[0]: unknown step key 'speed'"),
    (doc(STEP, "{axis: +E, angle_deg: 180, rate_deg_s: 12, stop_s: 30}"),
     "steps: the steps must bring the IMU block back"),
    ("name: t\nsteps:\n  - " + STEP + "\n", "steps: the steps must bring the IMU block back"),
    ("name: t\n", "steps: missing"),
    ("steps: []\n", "steps: [] is not allowed"),
    ("steps: {axis: +U}\n", "steps: {'axis': '+U'} is not allowed"),
    ("steps:\n  - 3\n", "steps[0]: 3 is not a step"),
    (doc(STEP) + "rate: 3\n", "unknown key 'rate'"),
    ("steps: [\n", "not valid YAML"),
    ("- 1\n- 2\n", "steps: missing"),
])
def test_bad_schedules_rejected_naming_the_field(text, expect):
    with pytest.raises(UserError) as err:
        S.loads(text, where="my.yaml")
    msg = str(err.value)
    assert msg.startswith("my.yaml: "), msg
    assert expect in msg, msg
    assert "\n" not in msg


def test_unrealisable_after_roll_is_fine_when_about_current_inner_axis():
    """Counterpart of the case above: after +E by 90 the inner axis is -N, so -N then +N..."""
    s = S.loads(doc("{axis: +E, angle_deg: 90, rate_deg_s: 12, stop_s: 1}",
                    "{axis: -N, angle_deg: 180, rate_deg_s: 12, stop_s: 1}")
                + "  - {axis: -N, angle_deg: 180, rate_deg_s: 12, stop_s: 1}\n"
                + "  - {axis: -E, angle_deg: 90, rate_deg_s: 12, stop_s: 1}\n")
    assert list(s.pieces.joint[s.pieces.phase == S.PHASE_TURN]) == [S.OUTER, S.INNER, S.INNER,
                                                                  S.OUTER]
    assert_allclose(s.end_joints, [0.0, 2 * np.pi])


def test_missing_file_names_it(tmp_path):
    with pytest.raises(UserError, match="nope.yaml.*cannot be read"):
        S.load(tmp_path / "nope.yaml")


# -- turntable.* keys ------------------------------------------------------------------------
def test_config_defaults_are_the_paper():
    cfg = TurntableConfig.from_dict(None)
    assert cfg.schedule() == S.yuan16()
    assert cfg.encoder_model().exact
    assert cfg.publish_rate(100.0) == 100.0
    assert TurntableConfig.from_dict({"publish_rate_hz": 10}).publish_rate(100.0) == 10.0


def test_config_builds_the_schedule_and_encoder(tmp_path):
    cfg = TurntableConfig.from_dict({"rate_deg_s": 10, "stop_s": 5, "accel_deg_s2": 2,
                                     "encoder": {"resolution_arcsec": 2, "latency_s": 0.001}})
    assert cfg.schedule() == S.yuan16(10.0, 5.0, 2.0)
    enc = cfg.encoder_model()
    assert enc.resolution_arcsec == 2.0 and enc.latency_ns == 1_000_000
    f = tmp_path / "mine.yaml"
    f.write_text(S.yuan16(stop_s=3).to_yaml())
    assert TurntableConfig.from_dict({"sequence": str(f)}).schedule().cycle_s == 16 * 18
    assert TurntableConfig.from_dict({"sequence": "none"}).schedule().cycle_ns == 0
    assert TurntableConfig.from_dict({"sequence": "schedule-4step.yaml"}).schedule().cycle_s == 180


@pytest.mark.parametrize("data,expect", [
    ({"sequence": "yuan17"}, "turntable.sequence: 'yuan17' is not a known sequence"),
    ({"rate_deg_s": 0}, "turntable.rate_deg_s: 0"),
    ({"stop_s": -3}, "turntable.stop_s: -3"),
    ({"accel_deg_s2": float("nan")}, "turntable.accel_deg_s2: nan"),
    ({"encoder": {"latency_s": 2}}, "turntable.encoder.latency_s: 2"),
    ({"speed": 1}, "unknown scenario key 'turntable.speed'"),
    ({"sequence": "nope.yaml"}, "turntable.sequence file 'nope.yaml': cannot be read"),
    ({"sequence": "schedule-4step.yaml", "rate_deg_s": 6},
     "turntable.rate_deg_s: 6.0 is not allowed with turntable.sequence='schedule-4step.yaml'"),
])
def test_config_rejects(data, expect):
    with pytest.raises(UserError) as err:
        TurntableConfig.from_dict(data)
    assert expect in str(err.value), str(err.value)


def test_config_rejects_bad_schedule_file_naming_file_and_field(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text(doc(STEP, "{axis: -U, angle_deg: 180, rate_deg_s: -1, stop_s: 30}"))
    with pytest.raises(UserError) as err:
        TurntableConfig.from_dict({"sequence": str(f)})
    assert f"turntable.sequence file '{f}': steps[1].rate_deg_s: -1" in str(err.value)


def test_section_keys():
    names = [it.name for it in SECTION.items]
    assert names == ["sequence", "rate_deg_s", "stop_s", "accel_deg_s2", "publish_rate_hz",
                     "tf_rate_hz", "encoder", "servo", "geometry"]
    assert set(S.BUILTIN) == {"yuan16", "none", "yuan16-improved", "single4",
                              "single-continuous", "dual8", "dual-continuous"}
    assert all(isinstance(v, str) and v for v in S.BUILTIN.values())
