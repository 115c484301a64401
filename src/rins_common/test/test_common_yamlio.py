"""Strict YAML: a duplicated key is an error naming the key and both lines."""
from __future__ import annotations

import pytest

from rins_common.errors import UserError
from rins_common.yamlio import load_strict


def test_reads_like_safe_load():
    text = "a: 1\nb: [1, 2.5, x]\nc: {d: null, e: true}\nbase: &b {k: 1}\nmerged: {<<: *b, j: 2}\n"
    assert load_strict(text, "t") == {"a": 1, "b": [1, 2.5, "x"], "c": {"d": None, "e": True},
                                      "base": {"k": 1}, "merged": {"k": 1, "j": 2}}
    assert load_strict("", "t") is None


def test_duplicated_top_level_key_names_key_and_lines():
    with pytest.raises(UserError) as e:
        load_strict("duration_s: 60\nimu: {rate_hz: 10}\nduration_s: 3600\n", "scenario 'x.yaml'")
    assert str(e.value) == ("scenario 'x.yaml': line 3: duplicated key 'duration_s' (first given "
                            "on line 1); allowed: each key once")


def test_duplicated_nested_key():
    with pytest.raises(UserError, match=r"line 4: duplicated key 'rate_hz' \(first given on line 2\)"):
        load_strict("imu:\n  rate_hz: 10\n  seed: 1\n  rate_hz: 20\n", "s")


def test_same_key_in_different_mappings_is_fine():
    assert load_strict("a: {x: 1}\nb: {x: 2}\n", "s") == {"a": {"x": 1}, "b": {"x": 2}}


def test_invalid_yaml_is_a_user_error():
    with pytest.raises(UserError, match=r"^s: not valid YAML \("):
        load_strict("a: [1, 2\n", "s")
