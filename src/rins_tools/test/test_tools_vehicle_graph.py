"""The run path's parameters on a moving vehicle: ``rins_tools.params`` gives the IMU node
the ``vehicle.*`` keys and the INS node its initial state (``initial.*``), the vehicle's
true state at t = 0 as the batch engine starts from; the INS node rebuilds it to the
last bits (the attitude through a rotation vector: 1e-16 rad)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rclpy.parameter import Parameter

from rins_common.errors import UserError
from rins_common.rotation import quat_conj, quat_mul, quat_to_rotvec
from rins_ins.node import InsNode, initial_state
from rins_kinematics.vehicle import Vehicle
from rins_tools import params as P
from rins_tools.scenario import load_scenario

pytestmark = pytest.mark.ros


def _flat(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def test_params_carry_the_vehicle_and_the_initial_state():
    sc = load_scenario("ship-transit")
    p = P.node_parameters(sc.values)
    # every vehicle key the scenario resolved (None, "the sea state's", left out)
    assert p["imu"]["vehicle"] == {k: v for k, v in sc.values["vehicle"].items()
                                   if v is not None}
    assert p["imu"]["vehicle"]["motion"] == "transit"
    # through the parameters file's YAML, as the node reads it
    text = P.params_yaml(p["ins"])
    initial = yaml.safe_load(text)["/**"]["ros__parameters"]["initial"]
    nav0 = initial_state(initial)
    s0 = Vehicle(sc.vehicle, sc.site).state(np.zeros(1, dtype=np.int64))
    assert (nav0.lat_rad, nav0.lon_rad, nav0.height_m) == (
        s0.lat_rad[0], s0.lon_rad[0], s0.height_m[0])
    assert np.array_equal(nav0.vel_n, s0.vel_n[0])
    d = quat_to_rotvec(quat_mul(quat_conj(s0.rot_n_vehicle[0]), nav0.rot_n_b))
    assert float(np.linalg.norm(d)) < 1e-15
    assert np.hypot(*nav0.vel_n[:2]) == pytest.approx(15 * 1852 / 3600, rel=0.004)
    # the static vehicle: no initial.* (the node starts at the site at rest, as before)
    moored = P.node_parameters(load_scenario("navgrade").values)
    assert "initial" not in moored["ins"] and moored["imu"]["vehicle"]["motion"] == "static"


def test_ins_node_starts_from_the_given_state(ros_context):
    initial = P.initial_parameters(load_scenario("ship-transit").values)
    overrides = [Parameter(k, value=v) for k, v in _flat({"initial": initial})]
    node = InsNode(context=ros_context, parameter_overrides=overrides
                   + [Parameter("mechanization", value="wander")])
    try:
        assert node.nav.vehicle0 is not None
        assert node.nav.vehicle0.lat_rad == initial["latitude_rad"]
        assert_allclose(node.nav.vehicle0.vel_n, initial["velocity_enu_m_s"], rtol=0, atol=0)
        assert node.config.mechanization == "wander"
    finally:
        node.destroy_node()
    with pytest.raises(UserError, match=r"initial\.longitude_rad: unset"):
        InsNode(context=ros_context, parameter_overrides=[
            Parameter("initial.latitude_rad", value=0.5)])
    with pytest.raises(UserError, match=r"initial\.velocity_enu_m_s"):
        InsNode(context=ros_context, parameter_overrides=[
            o for o in overrides if o.name != "initial.velocity_enu_m_s"] + [
            Parameter("initial.velocity_enu_m_s", value=[1.0, 2.0])])
