"""Declarative, validated configuration keys (ROS-free).

Each package describes its scenario keys once, as :class:`Key` objects with units,
ranges and a description. The same descriptions validate scenario YAML and
``--set`` values, declare the ROS parameters of the nodes (with descriptors and
ranges), and generate the key tables of the README. Values end up in frozen
dataclasses that the cores consume.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .errors import UserError

#: The six off-diagonal misalignment keys, in the order used by arrays and messages.
MISALIGNMENT_KEYS: tuple[str, ...] = ("xy", "xz", "yx", "yz", "zx", "zy")
#: (row, column) of each misalignment key in the 3x3 matrix.
MISALIGNMENT_INDEX: dict[str, tuple[int, int]] = {
    k: ("xyz".index(k[0]), "xyz".index(k[1])) for k in MISALIGNMENT_KEYS}


@dataclass(frozen=True)
class Key:
    """One configuration key.

    Parameters
    ----------
    name : str
        Key name within its section (carries its unit, e.g. ``bias_deg_h``).
    default : Any
        Default value (already of the right kind).
    doc : str
        One-line description for humans (README, ROS parameter descriptor).
    kind : str
        ``float``, ``int``, ``str``, ``bool``, ``vec3`` (3 floats),
        ``misalign`` (mapping of the six keys ``xy..zy`` to floats; missing keys 0;
        validated into a dict in :data:`MISALIGNMENT_KEYS` order),
        ``choice`` (one of ``choices``).
    lo, hi : float, optional
        Inclusive bounds (exclusive when ``lo_open``/``hi_open``) for numbers and
        every element of ``vec3``/``misalign``.
    """

    name: str
    default: Any
    doc: str
    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()

    def allowed(self) -> str:
        """Human description of what is allowed."""
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "str":
            return "a string"
        if self.kind == "bool":
            return "true or false"
        rng = self._range_text()
        if self.kind == "vec3":
            return "a list of 3 finite numbers" + (f", each {rng}" if rng else "")
        if self.kind == "misalign":
            return ("a mapping of " + ", ".join(MISALIGNMENT_KEYS) + " to finite numbers"
                    + (f", each {rng}" if rng else ""))
        what = "an integer" if self.kind == "int" else "a finite number"
        return what + (f" {rng}" if rng else "")

    def _range_text(self) -> str:
        parts = []
        if self.lo is not None:
            parts.append(("> " if self.lo_open else ">= ") + _fmt(self.lo))
        if self.hi is not None:
            parts.append(("< " if self.hi_open else "<= ") + _fmt(self.hi))
        return " and ".join(parts)

    def _in_range(self, x: float) -> bool:
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        if self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi):
            return False
        return True

    def _number(self, value: Any, path: str, integer: bool = False) -> float | int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
        if integer and (not float(value).is_integer()):
            raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
        if not math.isfinite(value):
            raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
        if not self._in_range(value):
            raise UserError(f"{path}: {value!r} is out of range; expected {self.allowed()}")
        return int(value) if integer else float(value)

    def validate(self, value: Any, path: str) -> Any:
        """Return the validated value or raise :class:`UserError` naming ``path``.

        A key whose default is ``None`` ("derived from other keys") also takes ``None``
        (``null`` in YAML: a resolved scenario stores it so).
        """
        if value is None and self.default is None:
            return None
        k = self.kind
        if k == "float":
            return self._number(value, path)
        if k == "int":
            return self._number(value, path, integer=True)
        if k == "bool":
            if not isinstance(value, bool):
                raise UserError(f"{path}: {value!r} is not allowed; expected true or false")
            return value
        if k in ("str", "choice"):
            if not isinstance(value, str) or (k == "choice" and value not in self.choices):
                raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
            return value
        if k == "vec3":
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
            if not isinstance(value, (list, tuple)) or len(value) != 3:
                raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
            for v in value:
                try:
                    self._number(v, path)
                except UserError:
                    raise UserError(
                        f"{path}: {list(value)!r} is not allowed; expected {self.allowed()}"
                    ) from None
            return tuple(float(v) for v in value)
        if k == "misalign":
            if not isinstance(value, Mapping):
                raise UserError(f"{path}: {value!r} is not allowed; expected {self.allowed()}")
            out = dict.fromkeys(MISALIGNMENT_KEYS, 0.0)
            for mk, mv in value.items():
                if mk not in MISALIGNMENT_INDEX:
                    raise UserError(f"{path}: unknown misalignment key {mk!r}; allowed: "
                                    + ", ".join(MISALIGNMENT_KEYS))
                out[mk] = self._number(mv, f"{path}.{mk}")
            return out
        raise AssertionError(f"unknown key kind {k}")


@dataclass(frozen=True)
class Section:
    """A named group of keys and sub-sections."""

    name: str
    items: tuple[Key | Section, ...]
    doc: str = ""

    def child(self, name: str) -> Key | Section | None:
        for it in self.items:
            if it.name == name:
                return it
        return None


def parse(section: Section, data: Mapping[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """Validate ``data`` against ``section``; fill defaults.

    Returns a nested dict of validated values. Unknown keys are an error, never ignored.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise UserError(f"{prefix or 'scenario'}: expected a mapping of keys, got {data!r}")
    out: dict[str, Any] = {}
    names = [it.name for it in section.items]
    for k in data:
        if k not in names:
            where = f"under '{prefix}'" if prefix else "at the top level"
            raise UserError(f"unknown scenario key '{_join(prefix, str(k))}'; allowed {where}: "
                            + ", ".join(names))
    for it in section.items:
        path = _join(prefix, it.name)
        if isinstance(it, Section):
            out[it.name] = parse(it, data.get(it.name), path)
        elif it.name in data:
            out[it.name] = it.validate(data[it.name], path)
        else:
            out[it.name] = it.validate(it.default, path) if it.default is not None else None
    return out


def iter_keys(section: Section, prefix: str = ""):
    """Yield ``(dotted_path, Key)`` for every key under ``section`` (depth first)."""
    for it in section.items:
        path = _join(prefix, it.name)
        if isinstance(it, Section):
            yield from iter_keys(it, path)
        else:
            yield path, it


def find_key(section: Section, dotted: str) -> Key | Section:
    """The key or section at ``dotted`` path; :class:`UserError` if there is none."""
    node: Key | Section = section
    walked = ""
    for part in dotted.split("."):
        if not isinstance(node, Section) or node.child(part) is None:
            allowed = ", ".join(it.name for it in node.items) if isinstance(node, Section) else ""
            raise UserError(f"unknown scenario key '{dotted}'"
                            + (f"; allowed under '{walked or 'top level'}': {allowed}"
                               if allowed else ""))
        node = node.child(part)  # type: ignore[assignment]
        walked = _join(walked, part)
    return node


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``dotted = 'a.b.c'``, creating mappings."""
    parts = dotted.split(".")
    node = data
    for p in parts[:-1]:
        nxt = node.get(p)
        if not isinstance(nxt, dict):
            nxt = {}
            node[p] = nxt
        node = nxt
    node[parts[-1]] = value


_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|min|h|d)?\s*$")
_DURATION_UNIT = {None: 1.0, "s": 1.0, "min": 60.0, "h": 3600.0, "d": 86400.0}


def parse_duration(text: str | float | int, what: str = "--duration") -> float:
    """Duration in seconds from ``90s``, ``30min``, ``2h``, ``14d`` or plain seconds.

    Raises :class:`UserError` for anything else, or for a non-positive duration.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value = float(text)
    else:
        m = _DURATION.match(str(text))
        if not m:
            raise UserError(f"{what}: {text!r} is not a duration; expected a positive number "
                            "of seconds or a number with s, min, h or d (e.g. 90s, 30min, 2h, 14d)")
        value = float(m.group(1)) * _DURATION_UNIT[m.group(2)]
    if not math.isfinite(value) or value <= 0:
        raise UserError(f"{what}: {text!r} is not allowed; expected a finite duration > 0")
    return value


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _fmt(x: float) -> str:
    return f"{x:g}"


__all__ = ["Key", "Section", "parse", "iter_keys", "find_key", "set_dotted", "parse_duration",
           "MISALIGNMENT_KEYS", "MISALIGNMENT_INDEX", "UserError"]


def misalignment_matrix(values: Mapping[str, float], scale: float = 1.0):
    """3x3 matrix with ``values[ij] * scale`` at row i, column j and zero diagonal.

    ``values`` is a validated ``misalign`` mapping (keys ``xy``..``zy``), so sensor
    i reads an extra ``M[i, j] * input_j`` (the paper's ``Gsf_ij``/``Asf_ij``, eqs. 3-4).
    """
    import numpy as np

    m = np.zeros((3, 3))
    for k, (i, j) in MISALIGNMENT_INDEX.items():
        m[i, j] = float(values.get(k, 0.0)) * scale
    return m
