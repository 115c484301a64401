"""imu.* keys: the contract's names, validation messages, navgrade, and the docs table."""
from importlib import resources
from pathlib import Path

import pytest
import yaml

from rins_common.config import iter_keys
from rins_common.errors import UserError
from rins_imu_sim.config import SECTION, ImuConfig

CONTRACT_KEYS = ["rate_hz", "seed", "gyro.bias_deg_h", "gyro.scale_factor_ppm",
                 "gyro.misalignment_arcsec", "gyro.arw_deg_rth", "accel.bias_ug",
                 "accel.scale_factor_ppm", "accel.misalignment_arcsec", "accel.vrw_ug_rthz"]
DOCS = Path(__file__).resolve().parents[3] / "docs" / "imu.md"


def test_contract_keys_exist_with_their_defaults():
    keys = dict(iter_keys(SECTION))
    for k in CONTRACT_KEYS:
        assert k in keys, k
    assert keys["rate_hz"].default == 100.0
    assert (keys["rate_hz"].lo, keys["rate_hz"].hi) == (1.0, 2000.0)
    cfg = ImuConfig.from_dict(None)
    assert cfg.rate_hz == 100.0 and cfg.gyro.bias_deg_h == (0.0, 0.0, 0.0)
    assert cfg.gyro.misalignment_arcsec == dict.fromkeys(("xy", "xz", "yx", "yz", "zx", "zy"),
                                                         0.0)


def test_every_key_name_carries_its_unit():
    units = ("_hz", "_deg_h", "_ppm", "_arcsec", "_deg_rth", "_ug", "_ug_rthz", "_s",
             "_degc", "_deg_h_rth", "_per_deg_s", "_per_g", "_per_g2", "_mm_s", "_m")
    for path, _key in iter_keys(SECTION):
        if path == "seed":
            continue
        assert path.endswith(units), path


@pytest.mark.parametrize("data, message", [
    ({"rate_hz": 0.5}, "imu.rate_hz: 0.5 is out of range; expected a finite number >= 1 and "
                       "<= 2000"),
    ({"gyro": {"bias_deg_h": [1, 2]}}, "imu.gyro.bias_deg_h: [1, 2] is not allowed; expected "
                                       "a list of 3 finite numbers"),
    ({"gyro": {"misalignment_arcsec": {"xx": 1}}}, "imu.gyro.misalignment_arcsec: unknown "
                                                  "misalignment key 'xx'"),
    ({"accel": {"vrw_ug_rthz": -1}}, "imu.accel.vrw_ug_rthz: -1 is out of range"),
    ({"gyro": {"bias_instability_tau_s": 0}}, "imu.gyro.bias_instability_tau_s: 0 is out of "
                                              "range; expected a finite number > 0"),
    ({"seed": 1.5}, "imu.seed: 1.5 is not allowed; expected an integer"),
    ({"gyro": {"bias": 1}}, "unknown scenario key 'imu.gyro.bias'"),
])
def test_bad_values_name_the_key_the_value_and_what_is_allowed(data, message):
    with pytest.raises(UserError) as exc:
        ImuConfig.from_dict(data)
    assert message in str(exc.value)


def test_round_trip_through_to_dict():
    cfg = ImuConfig.from_dict({"seed": 3, "gyro": {"bias_deg_h": [0.01, 0, 0],
                                                   "misalignment_arcsec": {"xz": 5}}})
    again = ImuConfig.from_dict(yaml.safe_load(yaml.safe_dump(cfg.to_dict())))
    assert again == cfg


def test_navgrade_switches_every_error_term_on():
    text = resources.files("rins_common").joinpath("scenarios", "navgrade.yaml").read_text()
    imu = yaml.safe_load(text)["imu"]
    cfg = ImuConfig.from_dict(imu)
    values = cfg.to_dict()
    for path, _key in iter_keys(SECTION):
        # (the block's mounting on the gimbal is an installation error, not the sensor's:
        # it would move only navgrade's attitude output; docs/gimbal.md)
        # (nor the size effect, accel.position_*_m: a navigation-grade INS compensates its
        # block's geometry; navgrade's lever_arm_m is that residual; docs/imu.md)
        if path in ("rate_hz", "seed", "mounting_misalignment_arcsec") \
                or path.startswith(("temperature.", "accel.position_")) \
                or path.endswith("_tau_s"):
            continue
        v = values
        for part in path.split("."):
            v = v[part]
        flat = list(v.values()) if isinstance(v, dict) else v if isinstance(v, list) else [v]
        assert any(x != 0 for x in flat), f"navgrade leaves {path} off"
    assert cfg.temperature.warmup_rise_degc > 0


def test_docs_document_every_key():
    text = DOCS.read_text()
    for path, _ in iter_keys(SECTION):
        assert f"`imu.{path}`" in text, f"docs/imu.md does not document imu.{path}"


def test_example_parameters_file_is_valid():
    from rins_common.site import Site
    from rins_turntable.config import TurntableConfig

    path = Path(__file__).resolve().parents[1] / "config" / "imu_sim.params.yaml"
    params = dict(yaml.safe_load(path.read_text())["imu_sim"]["ros__parameters"])
    params.pop("use_sim_time")
    params.pop("output_rate_hz")
    site = Site.from_dict(params.pop("site"))
    TurntableConfig.from_dict(params.pop("turntable"))
    cfg = ImuConfig.from_dict(params, prefix="")
    assert cfg.gyro.misalignment_arcsec["xz"] == 5.0 and site.latitude_deg == 36.0
