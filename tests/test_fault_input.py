"""Fault suite, part 1: bad input is refused with exit status 2 and one clear line.

Every case drives the real command line (``python -m rins_tools.cli``, the code behind
``./rins``) or a node's installed console script (as ``ros2 run`` starts it) in a
subprocess, and checks the contract: exit status 2, exactly one error line that names
the key or file, the value and what is allowed, and no Python traceback.

Most scenario cases go through ``batch --duration 1s`` (half a second each); the bag
cases through ``replay`` and ``report``; the node cases start each node with one bad
``--ros-args -p key:=value``. See docs/reliability.md for the list and the behaviour.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "rins_tools.cli"]
BATCH = [*CLI, "batch", "--duration", "1s"]


# ------------------------------------------------------------------------------ helpers
def run_cli(args: list[str], cwd: Path | None = None, timeout: float = 120,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env=env)


def assert_refused(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    """Exit 2, no traceback, exactly one ``rins: error:`` line (the last one) that
    contains every fragment; returns that line."""
    err = proc.stderr
    assert "Traceback" not in err, err
    assert proc.returncode == 2, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{err}"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in lines if "error" in ln.lower()]
    assert len(errors) == 1, err
    line = errors[0]
    assert line.startswith("rins: error: "), err
    assert lines[-1] == line, err
    for fragment in fragments:
        assert fragment in line, f"{fragment!r} not in {line!r}"
    return line


def needs_command(name: str) -> None:
    """Skip while ``./rins <name>`` is not implemented yet (another engineer writes it)."""
    if importlib.util.find_spec(f"rins_tools.commands.{name}") is None:
        pytest.skip(f"./rins {name} is not implemented yet (rins_tools/commands/{name}.py)")


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------ scenario via --set
SET_CASES = {
    # id: (--set items, fragments of the error line)
    "unknown-top-level-key": (["foo=1"], ["'foo'", "allowed", "duration_s", "imu"]),
    "unknown-nested-key": (["imu.gyro.bias_deg_hr=[0,0,0]"],
                           ["'imu.gyro.bias_deg_hr'", "allowed under 'imu.gyro'", "bias_deg_h"]),
    "unknown-section-key": (["imu.foo.bar=1"], ["'imu.foo.bar'", "allowed under 'imu'"]),
    "unknown-misalignment-key": (["imu.gyro.misalignment_arcsec={xq: 1}"],
                                 ["imu.gyro.misalignment_arcsec", "'xq'", "xy, xz, yx, yz"]),
    "section-instead-of-key": (["imu=3"], ["'imu' is a section", "rate_hz"]),
    "string-for-number": (["imu.rate_hz=fast"], ["imu.rate_hz", "'fast'", "a finite number"]),
    "number-for-vector": (["imu.gyro.bias_deg_h=0.01"],
                          ["imu.gyro.bias_deg_h", "0.01", "a list of 3 finite numbers"]),
    "short-vector": (["imu.gyro.bias_deg_h=[1,2]"],
                     ["imu.gyro.bias_deg_h", "[1, 2]", "a list of 3 finite numbers"]),
    "float-for-integer": (["imu.seed=1.5"], ["imu.seed", "1.5", "an integer"]),
    "number-for-string": (["turntable.sequence=12"], ["turntable.sequence", "12", "a string"]),
    "invalid-yaml-value": (["imu.rate_hz=[1"], ["imu.rate_hz", "'[1'", "not valid YAML"]),
    "nan-rate": (["imu.rate_hz=.nan"], ["imu.rate_hz", "nan", "a finite number"]),
    "nan-word": (["site.latitude_deg=nan"], ["site.latitude_deg", "nan", "a finite number"]),
    "inf-noise": (["imu.gyro.arw_deg_rth=.inf"], ["imu.gyro.arw_deg_rth", "inf",
                                                  "a finite number"]),
    "minus-inf-height": (["site.height_m=-.inf"], ["site.height_m", "-inf", "a finite number"]),
    "nan-in-vector": (["imu.gyro.bias_deg_h=[.nan,0,0]"],
                      ["imu.gyro.bias_deg_h", "nan", "a list of 3 finite numbers"]),
    "inf-misalignment": (["imu.gyro.misalignment_arcsec={xz: .inf}"],
                         ["imu.gyro.misalignment_arcsec.xz", "inf", "finite numbers"]),
    "zero-imu-rate": (["imu.rate_hz=0"], ["imu.rate_hz", "0", ">= 1"]),
    "negative-imu-rate": (["imu.rate_hz=-100"], ["imu.rate_hz", "-100", ">= 1"]),
    "zero-turn-rate": (["turntable.rate_deg_s=0"], ["turntable.rate_deg_s", "0", "> 0"]),
    "negative-turn-rate": (["turntable.rate_deg_s=-12"], ["turntable.rate_deg_s", "-12", "> 0"]),
    "zero-stop-time": (["turntable.stop_s=0"], ["turntable.stop_s", "0", "> 0"]),
    "negative-stop-time": (["turntable.stop_s=-30"], ["turntable.stop_s", "-30", "> 0"]),
    "zero-output-rate": (["ins.output_rate_hz=0"], ["ins.output_rate_hz", "0", "out of range"]),
    "latitude-above-90": (["site.latitude_deg=90.5"], ["site.latitude_deg", "90.5",
                                                       ">= -90 and <= 90"]),
    "latitude-below-minus-90": (["site.latitude_deg=-91"], ["site.latitude_deg", "-91",
                                                            ">= -90 and <= 90"]),
    "unknown-sequence": (["turntable.sequence=yuan17"],
                         ["turntable.sequence", "'yuan17'", "yuan16, none",
                          "schedule YAML file"]),
    "missing-schedule-file": (["turntable.sequence=/nonexistent/s.yaml"],
                              ["/nonexistent/s.yaml", "cannot be read", "a built-in sequence"]),
    "set-without-equals": (["imu.rate_hz"], ["--set", "'imu.rate_hz'", "KEY=VALUE"]),
    "set-empty-key": (["=3"], ["unknown scenario key ''", "allowed"]),
}


@pytest.mark.parametrize("sets,fragments", SET_CASES.values(), ids=SET_CASES.keys())
def test_bad_set(sets, fragments):
    args = list(BATCH)
    for item in sets:
        args += ["--set", item]
    assert_refused(run_cli(args), *fragments)


@pytest.mark.parametrize("value", ["0", "-3"])
def test_bad_duration_key(value):
    """``duration_s`` itself (no ``--duration`` to override it) must be > 0."""
    proc = run_cli([*CLI, "batch", "--set", f"duration_s={value}"])
    assert_refused(proc, "duration_s", value, "> 0")


# --------------------------------------------------------------------------- --duration
DURATION_CASES = {
    "abc": ("abc", ["--duration", "'abc'", "90s, 30min, 2h, 14d"]),
    "negative": ("-5s", ["--duration", "'-5s'", "positive"]),
    "zero": ("0", ["--duration", "'0'", "> 0"]),
    "zero-with-unit": ("0s", ["--duration", "'0s'", "> 0"]),
    "unknown-unit": ("5weeks", ["--duration", "'5weeks'", "s, min, h or d"]),
    "nan": ("nan", ["--duration", "'nan'"]),
    "overflow": ("1e400s", ["--duration", "'1e400s'", "finite"]),
}


@pytest.mark.parametrize("text,fragments", DURATION_CASES.values(), ids=DURATION_CASES.keys())
def test_bad_duration(text, fragments):
    # --duration=TEXT: a value starting with '-' must be attached to the option
    assert_refused(run_cli([*CLI, "batch", f"--duration={text}"]), *fragments)


# ------------------------------------------------------------------ scenario files
SCENARIO_FILES = {
    "unknown-top-level-key": ("duration_s: 1\nbogus: 3\n", ["'bogus'", "at the top level"]),
    "unknown-nested-key": ("duration_s: 1\nimu:\n  gyro:\n    bias_deg_hr: [0, 0, 0]\n",
                           ["'imu.gyro.bias_deg_hr'", "bias_deg_h"]),
    "wrong-type": ("duration_s: 1\nimu:\n  rate_hz: fast\n", ["imu.rate_hz", "'fast'",
                                                              "a finite number"]),
    "scalar-for-section": ("duration_s: 1\nimu:\n  gyro: 3\n", ["imu.gyro", "3",
                                                                "a mapping of keys"]),
    "nan": ("duration_s: 1\nimu:\n  rate_hz: .nan\n", ["imu.rate_hz", "nan", "a finite number"]),
    "infinite-bias": ("duration_s: 1\nimu:\n  accel:\n    bias_ug: [0, .inf, 0]\n",
                      ["imu.accel.bias_ug", "inf", "a list of 3 finite numbers"]),
    "negative-duration": ("duration_s: -3\n", ["duration_s", "-3", "> 0"]),
    "latitude": ("duration_s: 1\nsite:\n  latitude_deg: 123\n", ["site.latitude_deg", "123",
                                                                 ">= -90 and <= 90"]),
    "not-yaml": ("duration_s: [1\n", ["{path}", "not valid YAML"]),
    "binary": ("\x00\x01\x02", ["{path}", "not valid YAML"]),
    "a-list": ("- 1\n- 2\n", ["{path}", "expected a mapping of keys", "[1, 2]"]),
}


@pytest.mark.parametrize("text,fragments", SCENARIO_FILES.values(), ids=SCENARIO_FILES.keys())
def test_bad_scenario_file(tmp_path, text, fragments):
    path = write(tmp_path / "bad.yaml", text)
    proc = run_cli([*CLI, "batch", "--scenario", path])
    # the file is named when the file itself is the problem, the key otherwise
    assert_refused(proc, *(f.replace("{path}", str(path)) for f in fragments))


def test_missing_scenario_file(tmp_path):
    path = tmp_path / "nope.yaml"
    assert_refused(run_cli([*BATCH, "--scenario", path]), "--scenario", str(path),
                   "No such file")


def test_unknown_builtin_scenario():
    assert_refused(run_cli([*BATCH, "--scenario", "paper-fig4"]), "--scenario", "'paper-fig4'",
                   "paper-fig3", "or a YAML file")


# ------------------------------------------------------------------ schedule YAML files
def _steps(*steps: str) -> str:
    return "steps:\n" + "".join(f"  - {{{s}}}\n" for s in steps)


GOOD = 'axis: "+U", angle_deg: 180, rate_deg_s: 12, stop_s: 1'
SCHEDULE_FILES = {
    "zero-rate": (_steps('axis: "+U", angle_deg: 180, rate_deg_s: 0, stop_s: 1', GOOD),
                  ["steps[0].rate_deg_s", "0", "> 0 [deg/s]"]),
    "negative-rate": (_steps('axis: "+U", angle_deg: 180, rate_deg_s: -12, stop_s: 1', GOOD),
                      ["steps[0].rate_deg_s", "-12", "> 0 [deg/s]"]),
    "negative-stop": (_steps(GOOD, 'axis: "+U", angle_deg: 180, rate_deg_s: 12, stop_s: -1'),
                      ["steps[1].stop_s", "-1", ">= 0 [s]"]),
    "nan-angle": (_steps('axis: "+U", angle_deg: .nan, rate_deg_s: 12, stop_s: 1'),
                  ["steps[0].angle_deg", "nan", "a finite nonzero number of degrees"]),
    "infinite-angle": (_steps('axis: "+U", angle_deg: .inf, rate_deg_s: 12, stop_s: 1'),
                       ["steps[0].angle_deg", "inf", "a finite nonzero number of degrees"]),
    "unknown-axis": (_steps('axis: "+Q", angle_deg: 180, rate_deg_s: 12, stop_s: 1'),
                     ["steps[0].axis", "'+Q'", "+U, -E, +x"]),
    "not-yaml": ("this: is: not\n  - [", ["not valid YAML"]),
    "missing-step-key": (_steps('axis: "+U", rate_deg_s: 12, stop_s: 1'),
                         ["steps[0].angle_deg: missing", "axis, angle_deg, rate_deg_s, stop_s"]),
    "unknown-step-key": (_steps(GOOD + ", speed: 3"), ["steps[0]", "'speed'", "allowed"]),
    "missing-steps": ("name: x\n", ["steps: missing", "a mapping with 'steps'"]),
    "empty-steps": ("steps: []\n", ["steps: []", "a non-empty list"]),
    "not-periodic": (_steps('axis: "+U", angle_deg: 90, rate_deg_s: 12, stop_s: 1'),
                     ["back to its start attitude", "multiple of 360"]),
}


@pytest.mark.parametrize("text,fragments", SCHEDULE_FILES.values(), ids=SCHEDULE_FILES.keys())
def test_bad_schedule_file(tmp_path, text, fragments):
    path = write(tmp_path / "sched.yaml", text)
    proc = run_cli([*BATCH, "--set", f"turntable.sequence={path}"])
    assert_refused(proc, f"turntable.sequence file {str(path)!r}", *fragments)


def test_schedule_file_is_a_directory(tmp_path):
    d = tmp_path / "dir.yaml"
    d.mkdir()
    assert_refused(run_cli([*BATCH, "--set", f"turntable.sequence={d}"]), str(d),
                   "cannot be read", "Is a directory")


# ------------------------------------------------------------------ output targets
def test_json_into_missing_directory(tmp_path):
    target = tmp_path / "no" / "such" / "dir" / "s.json"
    assert_refused(run_cli([*BATCH, "--json", target]), "--json", str(target.parent),
                   "does not exist")


def test_json_is_a_directory(tmp_path):
    assert_refused(run_cli([*BATCH, "--json", tmp_path]), "--json", str(tmp_path),
                   "is a directory")


def test_batch_out_exists(tmp_path):
    assert_refused(run_cli([*BATCH, "--out", tmp_path]), "--out", str(tmp_path),
                   "already exists")


def test_run_bag_exists(tmp_path):
    needs_command("run")
    proc = run_cli([*CLI, "run", "--duration", "1s", "--bag", tmp_path])
    assert_refused(proc, "--bag", str(tmp_path), "exists")


def test_run_json_into_missing_directory(tmp_path):
    needs_command("run")
    target = tmp_path / "missing" / "s.json"
    proc = run_cli([*CLI, "run", "--duration", "1s", "--no-record", "--json", target])
    assert_refused(proc, "--json", str(target.parent), "does not exist")


def test_run_bad_scenario_key_starts_nothing(tmp_path):
    """run validates the scenario before it starts any process."""
    needs_command("run")
    proc = run_cli([*CLI, "run", "--duration", "1s", "--bag", tmp_path / "b",
                    "--set", "imu.rate_hz=-1"])
    assert_refused(proc, "imu.rate_hz", "-1")
    assert not (tmp_path / "b").exists()


def test_run_bad_speed():
    needs_command("run")
    proc = run_cli([*CLI, "run", "--duration", "1s", "--no-record", "--speed", "fast"])
    assert_refused(proc, "--speed", "'fast'", "max")


def test_analyze_bad_key():
    assert_refused(run_cli([*CLI, "analyze", "--duration", "1s", "--set", "imu.gyro.bias=1"]),
                   "'imu.gyro.bias'", "bias_deg_h")


# ------------------------------------------------------------------ bags: replay, report
@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    """A good batch bag (outputs only: no IMU data) and damaged copies of it."""
    root = tmp_path_factory.mktemp("bags")
    good = root / "good"
    proc = run_cli([*CLI, "batch", "--duration", "30s", "--out", good])
    assert proc.returncode == 0, proc.stderr
    out = {"good": good}
    mcap = next(good.glob("*.mcap"))
    data = mcap.read_bytes()
    mutations = {
        "truncated": data[: len(data) // 2],
        "tail-cut": data[:-64],
        # a run of zeros in the middle of the chunks: the index at the end is intact,
        # so the bag opens, but its messages are damaged
        "corrupted": data[: len(data) // 3] + bytes(1500) + data[len(data) // 3 + 1500:],
        "garbage": os.urandom(len(data)),
        "empty-mcap": b"",
    }
    for name, payload in mutations.items():
        d = root / name
        shutil.copytree(good, d)
        next(d.glob("*.mcap")).write_bytes(payload)
        out[name] = d
    unfinished = root / "unfinished"
    shutil.copytree(good, unfinished)
    (unfinished / "metadata.yaml").unlink()
    out["unfinished"] = unfinished
    bad_meta = root / "bad-metadata"
    shutil.copytree(good, bad_meta)
    (bad_meta / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    out["bad-metadata"] = bad_meta
    not_bag = root / "not-a-bag"
    not_bag.mkdir()
    (not_bag / "notes.txt").write_text("hello\n")
    out["not-a-bag"] = not_bag
    out["a-file"] = write(root / "a-file.mcap", "not a bag\n")
    out["missing"] = root / "missing"
    # a valid bag with no IMU, gimbal or INS data: just the scenario
    from rins_tools.bag import BagWriter, message_class
    bare = root / "scenario-only"
    with BagWriter(bare) as w:
        msg = message_class("std_msgs/msg/String")(data="duration_s: 1\n")
        w.write_msg("/rins/scenario", 0, msg)
    out["scenario-only"] = bare
    return out


BAG_CASES = {
    # id: (bag, fragments)
    "missing": ("missing", ["does not exist"]),
    "not-a-bag": ("not-a-bag", ["is not a rosbag2 bag", "no metadata.yaml"]),
    "a-file": ("a-file", ["is not a rosbag2 bag"]),
    "unfinished": ("unfinished", ["was not finalised"]),
    "bad-metadata": ("bad-metadata", ["cannot be read"]),
    "truncated": ("truncated", ["truncated or corrupted"]),
    "tail-cut": ("tail-cut", ["truncated or corrupted"]),
    "garbage": ("garbage", ["truncated or corrupted"]),
    "empty-mcap": ("empty-mcap", ["truncated or corrupted"]),
    "corrupted": ("corrupted", ["corrupted"]),
}


@pytest.mark.parametrize("name,fragments", BAG_CASES.values(), ids=BAG_CASES.keys())
def test_report_bad_bag(bags, tmp_path, name, fragments):
    needs_command("report")
    proc = run_cli([*CLI, "report", bags[name], "--out", tmp_path / "r"])
    assert_refused(proc, str(bags[name]), *fragments)


@pytest.mark.parametrize("name,fragments", BAG_CASES.values(), ids=BAG_CASES.keys())
def test_replay_bad_bag(bags, tmp_path, name, fragments):
    needs_command("replay")
    proc = run_cli([*CLI, "replay", bags[name], "--speed", "max", "--bag", tmp_path / "r"])
    assert_refused(proc, str(bags[name]), *fragments)


def test_replay_bag_without_imu_data(bags, tmp_path):
    """A batch bag has the INS outputs but no /rins/imu/data_raw to feed an INS."""
    needs_command("replay")
    proc = run_cli([*CLI, "replay", bags["good"], "--speed", "max", "--bag", tmp_path / "r"])
    assert_refused(proc, str(bags["good"]), "/rins/imu/data_raw")


def test_report_bag_without_ins_error(bags, tmp_path):
    needs_command("report")
    proc = run_cli([*CLI, "report", bags["scenario-only"], "--out", tmp_path / "r"])
    assert_refused(proc, str(bags["scenario-only"]), "/rins/ins/error")


def test_replay_non_ins_key(bags, tmp_path):
    """replay changes INS settings only: the recorded sensor data cannot change."""
    needs_command("replay")
    proc = run_cli([*CLI, "replay", bags["good"], "--set", "imu.rate_hz=10"])
    assert_refused(proc, "imu.rate_hz", "ins.")


def test_report_json_into_missing_directory(bags, tmp_path):
    needs_command("report")
    target = tmp_path / "missing" / "s.json"
    proc = run_cli([*CLI, "report", bags["good"], "--out", tmp_path / "r", "--json", target])
    assert_refused(proc, "--json", str(target.parent), "does not exist")


# ------------------------------------------------------------------ nodes, ros2 run style
NODE_SCRIPTS = {
    "turntable": ("rins_turntable", "turntable_node"),
    "imu": ("rins_imu_sim", "imu_sim_node"),
    "ins": ("rins_ins", "ins_node"),
}

NODE_CASES = {
    # id: (node, "name:=value", fragments of the one error line)
    "turntable-zero-rate": ("turntable", "turntable.rate_deg_s:=0.0",
                            ["turntable.rate_deg_s", "0.0", "> 0"]),
    "turntable-unknown-sequence": ("turntable", "turntable.sequence:=yuan17",
                                   ["turntable.sequence", "'yuan17'", "yuan16, none"]),
    "turntable-bad-schedule-file": ("turntable", "turntable.sequence:=/nonexistent/s.yaml",
                                    ["/nonexistent/s.yaml", "cannot be read"]),
    "turntable-string-rate": ("turntable", "turntable.stop_s:=abc",
                              ["turntable.stop_s", "'abc'", "a finite number"]),
    "turntable-unknown-parameter": ("turntable", "turntable.rate_deg_h:=12.0",
                                    ["turntable.rate_deg_h", "unknown parameter",
                                     "turntable.rate_deg_s"]),
    "imu-zero-rate": ("imu", "rate_hz:=0.0", ["rate_hz", "0.0", ">= 1"]),
    "imu-nan-bias": ("imu", "gyro.bias_deg_h:=[.nan,0.0,0.0]",
                     ["gyro.bias_deg_h", "nan", "a list of 3 finite numbers"]),
    "imu-short-vector": ("imu", "accel.bias_ug:=[1.0,2.0]",
                         ["accel.bias_ug", "[1.0, 2.0]", "a list of 3"]),
    "imu-latitude": ("imu", "site.latitude_deg:=95.0",
                     ["site.latitude_deg", "95.0", ">= -90 and <= 90"]),
    "imu-unknown-parameter": ("imu", "imu.rate_hz:=20.0",
                              ["imu.rate_hz", "unknown parameter", "rate_hz"]),
    "ins-latitude": ("ins", "site.latitude_deg:=-95.0",
                     ["site.latitude_deg", "-95.0", ">= -90 and <= 90"]),
    "ins-zero-output-rate": ("ins", "output_rate_hz:=0.0", ["output_rate_hz", "0.0"]),
    "ins-bad-choice": ("ins", "nav_frame:=gimbal", ["nav_frame", "'gimbal'", "one of"]),
    "ins-unknown-parameter": ("ins", "ins.output_rate_hz:=10.0",
                              ["ins.output_rate_hz", "unknown parameter", "output_rate_hz"]),
}


@pytest.mark.ros
@pytest.mark.parametrize("node,param,fragments", NODE_CASES.values(), ids=NODE_CASES.keys())
def test_node_refuses_bad_parameter(ros_domain, node, param, fragments):
    pkg, script = NODE_SCRIPTS[node]
    exe = ROOT / "install" / pkg / "lib" / pkg / script
    if not exe.exists():
        pytest.skip(f"{exe} is not built (./rins builds it)")
    try:
        proc = subprocess.run([str(exe), "--ros-args", "-p", param], capture_output=True,
                              text=True, timeout=20, env=ros_domain.env)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{script} started with the bad parameter {param} instead of refusing")
    out = proc.stdout + proc.stderr
    assert "Traceback" not in out, out
    assert proc.returncode != 0, out
    errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
    assert len(errors) == 1, out
    for fragment in fragments:
        assert fragment in errors[0], f"{fragment!r} not in {errors[0]!r}"


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory) -> Path:
    """A short bag recorded by ``./rins run`` (IMU and gimbal data: replayable)."""
    needs_command("replay")
    bag = tmp_path_factory.mktemp("run") / "bag"
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    proc = run_cli([*CLI, "run", "--duration", "3s", "--set", "imu.rate_hz=20", "--bag", bag],
                   env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return bag


def test_replay_bag_exists(run_bag, tmp_path):
    proc = run_cli([*CLI, "replay", run_bag, "--bag", tmp_path])
    assert_refused(proc, "--bag", str(tmp_path), "exists")


def test_replay_json_into_missing_directory(run_bag, tmp_path):
    target = tmp_path / "missing" / "s.json"
    proc = run_cli([*CLI, "replay", run_bag, "--json", target])
    assert_refused(proc, "--json", str(target.parent), "does not exist")


def test_replay_non_ins_key_of_a_run_bag(run_bag):
    proc = run_cli([*CLI, "replay", run_bag, "--set", "imu.gyro.bias_deg_h=[1,0,0]"])
    assert_refused(proc, "imu.gyro.bias_deg_h", "ins.")


def test_replay_bad_ins_value(run_bag):
    proc = run_cli([*CLI, "replay", run_bag, "--set", "ins.output_rate_hz=0"])
    assert_refused(proc, "ins.output_rate_hz", "0", "out of range")
