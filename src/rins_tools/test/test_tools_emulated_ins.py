"""The emulated unit's INS process: the analytic model's tracker as the INS node's
covariance model (ROS-free; the node side of the injection is tested in rins_ins)."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from rins_analytic.covariance import CovarianceTracker
from rins_common.errors import UserError
from rins_common.units import NS
from rins_ins.config import InsConfig
from rins_tools.alignment_seed import scenario_tracker
from rins_tools.emulated_ins import covariance_model
from rins_tools.scenario import load_scenario


def test_the_model_is_the_batch_engines_tracker():
    """From the latched scenario text the model builds the tracker the batch engine
    builds from the scenario (run and batch publish the same covariances)."""
    sc = load_scenario("navgrade", [], "20min")
    source = covariance_model(sc.to_yaml(), sc.ins)
    assert isinstance(source, CovarianceTracker)
    ref = scenario_tracker(sc)      # the batch engine's bag (seeded: navgrade aligns itself)
    for t_ns in (NS, 60 * NS + NS // 3, 600 * NS, 1200 * NS + NS // 3):   # aligned at 600 s
        cov, ctype = source(t_ns)
        assert_array_equal(cov, ref.position_covariance_enu(t_ns))
        assert ctype == ref.covariance_type
    assert np.all(np.diag(cov)[:2] > 0)


def test_no_stochastic_term_gives_no_source():
    sc = load_scenario("paper-fig2", [], "10min")
    assert covariance_model(sc.to_yaml(), sc.ins) is None


@pytest.mark.parametrize("text, words", [("imu: [1, 2", "not valid YAML"),
                                         ("- 1\n- 2\n", "not a mapping"),
                                         ("imu: {gyro: {nope: 1}}\n", "imu.gyro.nope")])
def test_a_scenario_it_cannot_use_is_a_user_error(text, words):
    with pytest.raises(UserError, match=words):
        covariance_model(text, InsConfig())


def _start(ros_domain, *ros_args):
    import os
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-m", "rins_tools.emulated_ins", "--ros-args",
                             *ros_args], env=dict(os.environ, **ros_domain.env),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.ros
def test_main_exits_2_with_one_line_on_a_bad_parameter(ros_domain):
    pytest.importorskip("rclpy")
    p = _start(ros_domain, "-p", "nav_frame:=gimbal")
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 2
    assert "Traceback" not in out
    lines = [ln for ln in out.splitlines() if "nav_frame" in ln]
    assert len(lines) == 1 and "block, vehicle" in lines[0]


@pytest.mark.ros
def test_main_takes_the_covariance_from_the_latched_scenario(ros_context, ros_domain):
    """The process wires the model in: the latched /rins/scenario of navgrade gives the
    node its fix covariance (logged), and SIGINT stops it cleanly."""
    import signal
    import threading

    import rclpy
    from std_msgs.msg import String

    from rins_common import topics
    from rins_common.ros_params import LATCHED_QOS

    node = rclpy.create_node("scenario_publisher", context=ros_context)
    pub = node.create_publisher(String, topics.SCENARIO, LATCHED_QOS)
    pub.publish(String(data=load_scenario("navgrade", [], "10min").to_yaml()))
    p = _start(ros_domain)
    lines: list[str] = []
    seen = threading.Event()

    def read() -> None:
        for line in p.stdout:
            lines.append(line)
            if "fix covariance from the scenario's sensor specification" in line:
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert seen.wait(60), "".join(lines)
    finally:
        p.send_signal(signal.SIGINT)
        p.wait(timeout=30)
        reader.join(timeout=5)
        node.destroy_node()
    assert p.returncode == 0, "".join(lines)
    assert "Traceback" not in "".join(lines)
