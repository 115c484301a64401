"""rins_common.options: the environment parsed once, checked, into one frozen object."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import pytest

from rins_common.errors import UserError
from rins_common.options import RuntimeOptions, ament_prefixes, from_environ, jit_enabled


def test_an_empty_environment_gives_the_defaults():
    assert from_environ({}) == RuntimeOptions()
    o = from_environ({})
    assert (o.root, o.domain_id, o.executor, o.trace_flow, o.jit, o.ament_prefixes) == \
        (None, None, "events", False, True, ())
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.executor = "single"  # type: ignore[misc]


def test_every_variable_is_read():
    o = from_environ({"RINS_ROOT": "/r", "ROS_DOMAIN_ID": " 42 ", "RINS_EXECUTOR": "single",
                      "RINS_TRACE_FLOW": "1", "RINS_NO_JIT": "yes",
                      "AMENT_PREFIX_PATH": os.pathsep.join(["/a", "", "/b"])})
    assert o == RuntimeOptions(root=Path("/r"), domain_id=42, executor="single",
                               trace_flow=True, jit=False, ament_prefixes=(Path("/a"), Path("/b")))
    assert o.root_or("/elsewhere") == Path("/r")
    assert from_environ({}).root_or("/elsewhere") == Path("/elsewhere")
    assert from_environ({"ROS_DOMAIN_ID": ""}).domain_id is None  # blank: unset


@pytest.mark.parametrize("value, fragments", [
    ("x", ("ROS_DOMAIN_ID", "'x'", "0..232")),
    ("233", ("ROS_DOMAIN_ID", "'233'", "out of range", "0..232")),
    ("-1", ("ROS_DOMAIN_ID", "'-1'", "out of range")),
])
def test_a_bad_domain_id_names_the_variable_the_value_and_what_is_allowed(value, fragments):
    with pytest.raises(UserError) as exc:
        from_environ({"ROS_DOMAIN_ID": value})
    for f in fragments:
        assert f in str(exc.value)


@pytest.mark.parametrize("name, value", [("RINS_EXECUTOR", "threads"),
                                         ("RINS_TRACE_FLOW", "maybe"), ("RINS_NO_JIT", "2")])
def test_other_bad_values_are_refused(name, value):
    with pytest.raises(UserError, match=f"{name}: '{value}' is not allowed"):
        from_environ({name: value})


@pytest.mark.parametrize("value, on", [("1", True), ("TRUE", True), ("on", True), ("", False),
                                       ("0", False), ("no", False), ("Off", False)])
def test_flags(value, on):
    assert from_environ({"RINS_TRACE_FLOW": value}).trace_flow is on
    assert from_environ({"RINS_NO_JIT": value}).jit is (not on)
    assert jit_enabled({"RINS_NO_JIT": value}) is (not on)


def test_the_import_time_readers_agree_with_from_environ_and_never_raise():
    assert jit_enabled({"RINS_NO_JIT": "2"}) is True   # main() reports it; the import goes on
    env = {"AMENT_PREFIX_PATH": "/x" + os.pathsep + "/y"}
    assert ament_prefixes(env) == from_environ(env).ament_prefixes
