"""Scenarios: the built-in ones, YAML files, ``--set`` overrides, validation (ROS-free).

A scenario is a YAML mapping with the top-level keys ``description``,
``duration_s``, ``site``, ``vehicle``, ``turntable``, ``imu`` and ``ins``. Each package
owns the keys of its section (``rins_common.site``, ``rins_kinematics.vehicle``,
``rins_turntable.config``,
``rins_imu_sim.config``, ``rins_ins.config``); this module only composes them.
Unknown keys are errors, never ignored.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from rins_common import site as _site
from rins_common.config import (
    MISALIGNMENT_KEYS,
    Key,
    Section,
    find_key,
    parse,
    parse_duration,
    set_dotted,
)
from rins_common.errors import UserError
from rins_common.yamlio import load_strict
from rins_imu_sim import config as _imu
from rins_ins import config as _ins
from rins_kinematics import vehicle as _vehicle
from rins_turntable import config as _turntable

#: The whole scenario schema (the README's key tables are generated from it).
SCHEMA = Section("", (
    Key("description", "", "one line saying what the scenario is for", kind="str"),
    Key("duration_s", 7200.0, "simulated duration [s]", lo=0.0, lo_open=True, hi=1e8),
    _site.SECTION,
    _vehicle.SECTION,
    _turntable.SECTION,
    _imu.SECTION,
    _ins.SECTION,
))

#: Scenario run by ``./rins run`` with no --scenario.
DEFAULT_SCENARIO = "quickstart"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: one frozen config per package plus the resolved values."""

    name: str
    description: str
    duration_s: float
    site: _site.Site
    vehicle: _vehicle.VehicleConfig
    turntable: _turntable.TurntableConfig
    imu: _imu.ImuConfig
    ins: _ins.InsConfig
    values: Mapping[str, Any]

    def to_yaml(self) -> str:
        """The resolved scenario (every key, defaults filled) as YAML."""
        return yaml.safe_dump(_plain({"name": self.name, **self.values}), sort_keys=False)


def builtin_names() -> dict[str, str]:
    """Built-in scenario names with their one-line descriptions, sorted by name."""
    out = {}
    for f in sorted(resources.files("rins_common").joinpath("scenarios").iterdir(),
                    key=lambda p: p.name):
        if f.name.endswith(".yaml"):
            data = yaml.safe_load(f.read_text()) or {}
            out[f.name[:-5]] = str(data.get("description", ""))
    return out


def _builtin_files() -> list[str]:
    """The built-in scenario names (file names only: no YAML parsed, unlike
    :func:`builtin_names`, so loading one costs one file)."""
    return sorted(f.name[:-5] for f in resources.files("rins_common").joinpath(
        "scenarios").iterdir() if f.name.endswith(".yaml"))


def _read(name_or_file: str) -> tuple[str, dict[str, Any]]:
    if name_or_file.endswith((".yaml", ".yml")) or "/" in name_or_file:
        path = Path(name_or_file)
        try:
            text = path.read_text()
        except OSError as exc:
            raise UserError(f"--scenario: cannot read {name_or_file!r} ({exc.strerror})") from None
        name = path.stem
    else:
        names = _builtin_files()
        if name_or_file not in names:
            raise UserError(f"--scenario: {name_or_file!r} is not a built-in scenario; allowed: "
                            + ", ".join(names) + ", or a YAML file")
        text = resources.files("rins_common").joinpath("scenarios", name_or_file + ".yaml"
                                                       ).read_text()
        name = name_or_file
    data = load_strict(text, f"scenario {name_or_file!r}")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise UserError(f"scenario {name_or_file!r}: expected a mapping of keys, got {data!r}")
    data.pop("name", None)
    return name, data


def parse_set(item: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE parsed as YAML; the key must exist in the schema."""
    if "=" not in item:
        raise UserError(f"--set: {item!r} is not allowed; expected KEY=VALUE "
                        "(e.g. imu.gyro.bias_deg_h=[0.01,0,0])")
    key, text = item.split("=", 1)
    key = key.strip()
    parent, _, last = key.rpartition(".")
    if last in MISALIGNMENT_KEYS and parent:
        node = find_key(SCHEMA, parent)      # one term of a misalignment mapping
        if not (isinstance(node, Key) and node.kind == "misalign"):
            node = find_key(SCHEMA, key)
    else:
        node = find_key(SCHEMA, key)
    if isinstance(node, Section):
        raise UserError(f"--set: '{key}' is a section, not a key; its keys: "
                        + ", ".join(it.name for it in node.items))
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise UserError(f"--set {key}: {text!r} is not valid YAML") from None
    if isinstance(value, str) and value.lower() in (".nan", "nan", "inf", "-inf", ".inf"):
        value = float(value.lstrip("."))
    return key, value


def load_scenario(name_or_file: str | None = None, sets: Iterable[str] = (),
                  duration: str | None = None) -> Scenario:
    """Validated scenario from a built-in name or a file, with overrides applied."""
    name, data = _read(name_or_file or DEFAULT_SCENARIO)
    for item in sets:
        key, value = parse_set(item)
        set_dotted(data, key, value)
    if duration is not None:
        data["duration_s"] = parse_duration(duration)
    return from_dict(name, data)


def from_dict(name: str, data: Mapping[str, Any]) -> Scenario:
    """Validated scenario from a mapping (e.g. the YAML stored in a bag)."""
    values = parse(SCHEMA, dict(data))
    sc = Scenario(
        name=name, description=values["description"], duration_s=values["duration_s"],
        site=_site.Site(**values["site"]),
        vehicle=_vehicle.VehicleConfig.from_dict(values["vehicle"]),
        turntable=_turntable.TurntableConfig.from_dict(values["turntable"]),
        imu=_imu.ImuConfig.from_dict(values["imu"]),
        ins=_ins.InsConfig.from_dict(values["ins"]),
        values=values)
    sc.vehicle.check_duration(sc.site, sc.duration_s)
    return sc


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def keys_markdown() -> str:
    """The table of every scenario key (docs/scenario-keys.md is this text; a test
    keeps the file in step with the code)."""
    from rins_common.config import iter_keys

    lines = ["# Scenario keys", "",
             "Generated from the code by `tools/gen_keys_doc.py` (a test fails when this file",
             "is out of date). Every key is a dotted path for `--set KEY=VALUE` and a key of the",
             "scenario YAML; the unit is in the name. Unknown keys are errors (exit 2).", ""]
    sections: dict[str, list[str]] = {}
    for path, key in iter_keys(SCHEMA):
        top = path.split(".")[0] if "." in path else "(top level)"
        default = key.default
        if isinstance(default, dict):
            default = "{" + ", ".join(f"{k}: {v:g}" for k, v in default.items() if v) + "}"
        elif isinstance(default, (list, tuple)):
            default = "[" + ", ".join(f"{v:g}" for v in default) + "]"
        elif isinstance(default, float):
            default = f"{default:g}"
        sections.setdefault(top, []).append(
            f"| `{path}` | {default if default not in ('', None) else '—'} | "
            f"{key.allowed()} | {key.doc} |")
    for top, rows in sections.items():
        doc = SCHEMA.child(top).doc if top != "(top level)" else ""  # type: ignore[union-attr]
        lines += [f"## {top}", ""] + ([doc, ""] if doc else [])
        lines += ["| key | default | allowed | meaning |", "|---|---|---|---|", *rows, ""]
    return "\n".join(lines)
