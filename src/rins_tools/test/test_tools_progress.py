"""rins_tools.progress: the live progress line (ROS-free, a fake clock and stream)."""
from __future__ import annotations

import io

from rins_tools.progress import Progress, format_duration, gimbal_where


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_format_duration():
    assert [format_duration(x) for x in (None, -1, 5, 95, 3725, 2 * 86400 + 7200)] == \
        ["--", "--", "5s", "1m35s", "1h02m", "2d02h"]


def test_log_lines_every_tenth_speed_and_eta():
    out, clock = io.StringIO(), FakeClock()
    p = Progress(100.0, stream=out, tty=False, clock=clock)
    for i in range(0, 101):  # 10 s simulated per wall second: 10x
        clock.t = i * 0.1
        p.update(float(i), "cycle 0 step 1/16 stop", 0.01)
    p.update(100.0, force=True)  # the end: not printed twice
    lines = out.getvalue().splitlines()
    assert len(lines) == 10 and lines[-1].startswith("sim     100.0/100.0 s  100.0%")
    assert "10.0x" in lines[-1] and "ETA     0s" in lines[-1]
    assert "step 1/16 stop" in lines[0] and "radial 0.0100 nmi" in lines[0]


def test_terminal_line_is_rewritten_in_place():
    out, clock = io.StringIO(), FakeClock()
    p = Progress(10.0, stream=out, tty=True, clock=clock)
    p.update(1.0, lambda: "where")
    clock.t = 0.1
    p.update(2.0)          # too soon: no redraw
    clock.t = 0.3
    p.update(3.0, radial_nmi=float("nan"))
    p.message("hello")
    p.finish()
    text = out.getvalue()
    assert text.count("\r") >= 3 and "hello\n" in text and "radial -" in text
    assert "sim       2.0" not in text


def test_gimbal_where_names_cycle_step_and_phase():
    from rins_kinematics.schedule import builtin

    where = gimbal_where(builtin("yuan16"))
    assert where(0) == "cycle 0 step 1/16 stop"
    assert where(35 * 10**9) == "cycle 0 step 1/16 turn"  # yuan16: 30 s stop, then a turn
    assert where(720 * 10**9).startswith("cycle 1 step 1/16")
    assert gimbal_where(builtin("none"))(10**9) == "no rotation"
