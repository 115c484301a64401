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
                                                   "ins.height_reference=site",
                                                   "vehicle.sea_state=none"], "4.5h"))
    assert float(np.max(res.errors.radial_error_m)) > 1e3


def test_lever_arm_on_a_moving_vehicle_is_modelled():
    """imu.lever_arm_m is accepted on a moving vehicle and reaches the engine's truth
    (VehicleTruth models it; the exact terms are tested against quadrature in
    rins_kinematics): the increments change by the centripetal and tangential terms."""
    from rins_common.timing import sample_times_ns
    from rins_tools.batch import BatchEngine

    t = sample_times_ns(100.0, 2990, 3100)                 # a turn start at 30 s
    dv = [BatchEngine(load_scenario("ship-moored", sets, "60s")).truth.increments(t)[1]
          for sets in ([], ["imu.lever_arm_m=[0.1,0,0]"])]
    assert 1e-7 < float(np.max(np.abs(dv[1] - dv[0]))) < 1e-1


def test_ship_scenarios_resolve_and_roundtrip_their_yaml():
    import yaml

    from rins_tools.scenario import from_dict
    for name in ("ship-moored", "ship-transit"):
        sc = load_scenario(name)
        again = from_dict(name, {k: v for k, v in yaml.safe_load(sc.to_yaml()).items()
                                 if k != "name"})
        assert again.vehicle.motion == sc.vehicle.motion
        np.testing.assert_array_equal(again.vehicle.amplitude, sc.vehicle.amplitude)


def test_route_rhumb_and_random_sea_scenarios_run_and_bad_ones_exit_2(tmp_path):
    """The new vehicle.* keys through the scenario loader: a route (the installed example),
    a rhumb line and a random sea run; a bad route file and a rhumb line into the pole
    are bad input naming the key."""
    for sets in (["vehicle.route_file=route-patrol.yaml"], ["vehicle.track=rhumb"],
                 ["vehicle.random_sea=true", "vehicle.sea_seed=5"]):
        res = simulate(load_scenario("ship-transit", sets, "30s"))
        assert np.all(np.isfinite(res.errors.radial_error_m))
    bad = tmp_path / "r.yaml"
    bad.write_text("waypoints: [[36.1, 127.1]]\nturn_radius_m: 5\n")
    with pytest.raises(UserError, match=r"turn_radius_m: 5 .*allowed: >= 29\.7"):
        load_scenario("ship-transit", [f"vehicle.route_file={bad}"])
    with pytest.raises(UserError, match=r"vehicle\.track: rhumb"):
        load_scenario("polar-transit", ["vehicle.track=rhumb"], "2h")
