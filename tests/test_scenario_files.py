"""Scenario and schedule files given by a user: a duplicated key is exit 2, not last-one-wins."""
from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _rins(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROOT / "rins"), *args], capture_output=True, text=True,
                          timeout=300)


def test_scenario_file_with_a_duplicated_key_is_exit_2(tmp_path):
    f = tmp_path / "twice.yaml"
    f.write_text("description: x\nduration_s: 60\nimu:\n  rate_hz: 10\nduration_s: 3600\n")
    proc = _rins("batch", "--scenario", str(f))
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (f"scenario {str(f)!r}: line 5: duplicated key 'duration_s' (first given on line 2)"
            in proc.stderr)


def test_schedule_file_with_a_duplicated_step_field_is_exit_2(tmp_path):
    sched = tmp_path / "steps.yaml"
    sched.write_text("steps:\n  - {axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: 30, "
                     "stop_s: 10}\n  - {axis: -U, angle_deg: 180, rate_deg_s: 12, stop_s: 30}\n")
    proc = _rins("batch", "--scenario", "ideal", "--duration", "60s",
                 "--set", f"turntable.sequence={sched}")
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "line 2: duplicated key 'stop_s' (first given on line 2)" in proc.stderr
