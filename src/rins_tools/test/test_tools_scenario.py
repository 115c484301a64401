"""Scenario composition: built-ins load, overrides apply, the key table is current."""
from __future__ import annotations

from pathlib import Path

import pytest

from rins_common.errors import UserError
from rins_tools.scenario import builtin_names, from_dict, keys_markdown, load_scenario

ROOT = Path(__file__).resolve().parents[3]

CONTRACT_SCENARIOS = ("paper-fig2", "paper-fig3", "paper-fig2-fixed", "paper-fig3-fixed",
                      "ideal", "navgrade")


def test_every_contract_scenario_is_built_in_and_valid():
    names = builtin_names()
    for name in CONTRACT_SCENARIOS:
        assert name in names and names[name]
        load_scenario(name)


def test_contract_scenarios_have_the_contract_errors():
    f2 = load_scenario("paper-fig2")
    assert f2.site.latitude_deg == 36.0 and f2.site.longitude_deg == 127.0
    assert f2.turntable.sequence == "yuan16" and f2.imu.gyro.bias_deg_h == (0.01, 0.0, 0.0)
    f3 = load_scenario("paper-fig3")
    assert f3.imu.gyro.misalignment_arcsec["xz"] == 5.0
    assert sum(abs(v) for v in f3.imu.gyro.misalignment_arcsec.values()) == 5.0
    assert load_scenario("paper-fig3-fixed").turntable.sequence == "none"


def test_set_and_duration_override():
    s = load_scenario("ideal", ["imu.gyro.bias_deg_h=[0.01,0,0]", "site.latitude_deg=45"], "2h")
    assert s.imu.gyro.bias_deg_h == (0.01, 0.0, 0.0)
    assert s.site.latitude_deg == 45.0 and s.duration_s == 7200.0


def test_resolved_yaml_round_trips():
    import yaml
    s = load_scenario("navgrade", ["imu.gyro.misalignment_arcsec.xz=3"])
    data = yaml.safe_load(s.to_yaml())
    name = data.pop("name")
    again = from_dict(name, data)
    assert again.values == s.values


@pytest.mark.parametrize("item, words", [
    ("imu.gyro.bias_deg_h=0.01", ["imu.gyro.bias_deg_h", "list of 3"]),
    ("imu.nope=1", ["unknown scenario key 'imu.nope'", "rate_hz"]),
    ("site.latitude_deg=91", ["site.latitude_deg", "91", "<= 90"]),
    ("imu.rate_hz=.nan", ["imu.rate_hz", "nan"]),
])
def test_bad_overrides_name_key_value_and_allowed(item, words):
    with pytest.raises(UserError) as exc:
        load_scenario("ideal", [item])
    for w in words:
        assert w in str(exc.value)


def test_key_table_in_docs_is_current():
    doc = (ROOT / "docs" / "scenario-keys.md").read_text()
    assert doc == keys_markdown(), "run tools/gen_keys_doc.py"
