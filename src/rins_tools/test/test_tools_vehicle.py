"""The vehicle scenarios through the batch engine (short runs; the floors are in
bench/bench_vehicle.py)."""
import numpy as np
import pytest

from rins_common.errors import UserError
from rins_tools.batch import simulate
from rins_tools.scenario import builtin_names, load_scenario


def test_vehicle_scenarios_are_built_in():
    assert {"ship-moored", "ship-transit", "ideal-transit", "polar-transit"} <= set(builtin_names())


def test_static_default_keeps_the_moored_truth():
    sc = load_scenario("ideal")
    assert not sc.vehicle.moving and sc.ins.mechanization == "geodetic"


@pytest.mark.parametrize("name", ["ideal-transit", "polar-transit"])
def test_transit_floor_short_without_heave(name):
    """10 min of the error-free transits without heave: below 2 mm (measured 0.84 mm for
    ideal-transit). With heave the held vertical channel (v_U = 0) misses the Coriolis
    term 2 W cos(L) v_U of the true heave velocity, an east velocity error 2 W cos(L)
    (h(t) - h(0)): 2.5 cm in 10 min; the external height reference that removes it is
    not built yet (docs/vehicle.md)."""
    res = simulate(load_scenario(name, ["vehicle.heave_amplitude_m=[0,0,0]"], "10min"))
    assert len(res.t_ns) == 600
    assert float(np.max(res.errors.radial_error_m)) < 2e-3


def test_geodetic_mechanization_fails_across_the_pole():
    """The reason for ins.mechanization: wander: the geodetic kernel loses the position
    at the pole (polar-transit reaches it after 4.0 h)."""
    res = simulate(load_scenario("polar-transit", ["ins.mechanization=geodetic",
                                                   "vehicle.sea_state=none"], "4.5h"))
    assert float(np.max(res.errors.radial_error_m)) > 1e3


def test_lever_arm_on_a_moving_vehicle_is_bad_input():
    with pytest.raises(UserError, match=r"imu\.lever_arm_m.*vehicle\.motion"):
        load_scenario("ship-moored", ["imu.lever_arm_m=[0.1,0,0]"])


def test_ship_scenarios_resolve_and_roundtrip_their_yaml():
    import yaml

    from rins_tools.scenario import from_dict
    for name in ("ship-moored", "ship-transit"):
        sc = load_scenario(name)
        again = from_dict(name, {k: v for k, v in yaml.safe_load(sc.to_yaml()).items()
                                 if k != "name"})
        assert again.vehicle.motion == sc.vehicle.motion
        np.testing.assert_array_equal(again.vehicle.amplitude, sc.vehicle.amplitude)
