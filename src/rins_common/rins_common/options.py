"""Settings from the environment: read once per ``main()`` into one frozen object (ROS-free).

Every environment variable that changes what rins does is parsed here and nowhere else;
each entry point (``rins_tools.cli.main``, the ``recorder`` and ``player`` mains, every
node through ``rins_common.ros_params.run_node``) calls :func:`from_environ` once and
passes the :class:`RuntimeOptions` (or the one field a callee needs) down. A bad value is a
:class:`~rins_common.errors.UserError` naming the variable, the value and what is allowed,
so it stops a command before anything runs (exit 2), like a bad scenario key.

=====================  =========================================================  =========
variable               meaning                                                    default
=====================  =========================================================  =========
``RINS_ROOT``          the repository (where ``bags/`` lives); set by ``./rins``  unset
``ROS_DOMAIN_ID``      the ROS domain of a run, 0..232; unset: a private one      unset
``RINS_EXECUTOR``      ``events`` (rclpy's EventsExecutor) or ``single``          events
``RINS_TRACE_FLOW``    every flow ack and clock step on stderr (a flag)           off
``RINS_NO_JIT``        run the interpreted kernels instead of numba (a flag)      off
``AMENT_PREFIX_PATH``  install prefixes searched for schedule files               unset
=====================  =========================================================  =========

A flag is ``1``, ``true``, ``yes`` or ``on`` (set) or empty, ``0``, ``false``, ``no`` or
``off`` (not set), in any case.

Two readers cannot wait for a ``main()``: :mod:`rins_common.jit` decides at import
whether the kernels are compiled (:func:`jit_enabled`, see there why), and the schedule
file search of ``rins_kinematics.schedule`` falls back to :func:`ament_prefixes` when no
prefixes are passed. Both go through the same parsers as :func:`from_environ`.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .errors import UserError

#: ``RINS_EXECUTOR`` values: rclpy's EventsExecutor, or the classic SingleThreadedExecutor.
EXECUTORS: tuple[str, ...] = ("events", "single")
#: Largest ROS_DOMAIN_ID accepted (the DDS port mapping of ROS 2 allows 0..232).
MAX_DOMAIN_ID = 232

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("", "0", "false", "no", "off")


@dataclass(frozen=True)
class RuntimeOptions:
    """The process's settings from the environment (see the module table).

    Attributes
    ----------
    root : Path or None
        ``RINS_ROOT``: the repository root; None when unset.
    domain_id : int or None
        ``ROS_DOMAIN_ID``; None when unset (a run then reserves a private domain).
    executor : str
        ``RINS_EXECUTOR``: one of :data:`EXECUTORS`.
    trace_flow : bool
        ``RINS_TRACE_FLOW``: print every flow ack and clock step.
    jit : bool
        Not ``RINS_NO_JIT``: compile the numerical kernels (when numba is installed).
    ament_prefixes : tuple of Path
        ``AMENT_PREFIX_PATH``, split, empty entries dropped.
    """

    root: Path | None = None
    domain_id: int | None = None
    executor: str = "events"
    trace_flow: bool = False
    jit: bool = True
    ament_prefixes: tuple[Path, ...] = ()

    def root_or(self, default: str | Path) -> Path:
        """``RINS_ROOT``, else ``default`` (e.g. the working directory)."""
        return self.root if self.root is not None else Path(default)


def from_environ(environ: Mapping[str, str]) -> RuntimeOptions:
    """Parse and check the settings of ``environ`` (``os.environ`` in a ``main()``).

    Raises
    ------
    UserError
        Naming the variable, its value and what is allowed.
    """
    root = environ.get("RINS_ROOT", "")
    executor = environ.get("RINS_EXECUTOR", "").strip().lower() or "events"
    if executor not in EXECUTORS:
        raise UserError(f"RINS_EXECUTOR: {environ['RINS_EXECUTOR']!r} is not allowed; "
                        f"expected one of {', '.join(EXECUTORS)} (or unset it)")
    return RuntimeOptions(root=Path(root) if root else None,
                          domain_id=_domain_id(environ.get("ROS_DOMAIN_ID", "")),
                          executor=executor,
                          trace_flow=_flag(environ, "RINS_TRACE_FLOW"),
                          jit=not _flag(environ, "RINS_NO_JIT"),
                          ament_prefixes=ament_prefixes(environ))


def jit_enabled(environ: Mapping[str, str] | None = None) -> bool:
    """Whether ``RINS_NO_JIT`` leaves the kernels compiled (``environ`` default: this
    process's environment). For :mod:`rins_common.jit`, which must decide at import,
    before any ``main()`` runs: a bad value counts as unset here (the kernels compile)
    and :func:`from_environ`, called by every ``main()``, refuses it with exit 2."""
    try:
        return not _flag(os.environ if environ is None else environ, "RINS_NO_JIT")
    except UserError:
        return True


def ament_prefixes(environ: Mapping[str, str] | None = None) -> tuple[Path, ...]:
    """``AMENT_PREFIX_PATH`` as paths (``environ`` default: this process's environment)."""
    text = (os.environ if environ is None else environ).get("AMENT_PREFIX_PATH", "")
    return tuple(Path(p) for p in text.split(os.pathsep) if p)


def _flag(environ: Mapping[str, str], name: str) -> bool:
    value = environ.get(name, "")
    text = value.strip().lower()
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise UserError(f"{name}: {value!r} is not allowed; expected 1, true, yes or on to set "
                    "it, or 0, false, no, off or empty (or unset it)")


def _domain_id(value: str) -> int | None:
    text = value.strip()
    if not text:
        return None
    try:
        domain_id = int(text)
    except ValueError:
        raise UserError(f"ROS_DOMAIN_ID: {text!r} is not allowed; expected an integer "
                        f"0..{MAX_DOMAIN_ID} (or unset it for a private domain)") from None
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise UserError(f"ROS_DOMAIN_ID: {text!r} is out of range; expected 0..{MAX_DOMAIN_ID}")
    return domain_id


__all__ = ["RuntimeOptions", "from_environ", "jit_enabled", "ament_prefixes", "EXECUTORS",
           "MAX_DOMAIN_ID"]
