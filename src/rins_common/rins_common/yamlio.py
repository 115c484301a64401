"""Strict YAML reading of user files: scenarios, schedules, routes (ROS-free).

PyYAML's ``safe_load`` lets a repeated mapping key silently win (``duration_s: 60`` then
``duration_s: 3600`` is 3600), which hides a user's mistake. :func:`load_strict` reads
with the same safe constructors but refuses a duplicated key, naming it, its line and the
line of its first occurrence.
"""
from __future__ import annotations

from typing import Any

import yaml

from .errors import UserError


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader whose mappings refuse a key given twice."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False
                       ) -> dict[Any, Any]:
    loader.flatten_mapping(node)          # merge keys (<<) first, as SafeLoader does
    seen: dict[Any, yaml.Node] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            first = seen.get(key)
        except TypeError:                 # an unhashable key: let the base class report it
            break
        if first is not None:
            raise yaml.constructor.ConstructorError(
                None, None,
                f"duplicated key {key!r} (first given on line {first.start_mark.line + 1})",
                key_node.start_mark)
        seen[key] = key_node
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_strict(text: str, where: str) -> Any:
    """Parse YAML ``text`` like ``yaml.safe_load``, refusing duplicated mapping keys.

    Parameters
    ----------
    text : str
        The document.
    where : str
        What the text is, for the message (``"scenario file 'x.yaml'"``).

    Returns
    -------
    object
        The document (``None`` for an empty one).

    Raises
    ------
    UserError
        On invalid YAML or a duplicated key: ``{where}: not valid YAML (...)`` or
        ``{where}: line 4: duplicated key 'duration_s' (first given on line 2); ...``.
    """
    try:
        return yaml.load(text, Loader=_StrictLoader)   # a SafeLoader subclass: safe
    except yaml.constructor.ConstructorError as exc:
        if exc.problem and exc.problem.startswith("duplicated key"):
            line = exc.problem_mark.line + 1 if exc.problem_mark else "?"
            raise UserError(f"{where}: line {line}: {exc.problem}; allowed: each key once") \
                from None
        raise UserError(f"{where}: not valid YAML ({str(exc).splitlines()[0]})") from None
    except yaml.YAMLError as exc:
        raise UserError(f"{where}: not valid YAML ({str(exc).splitlines()[0]})") from None


__all__ = ["load_strict"]
