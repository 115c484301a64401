"""The emulated unit's INS process: ``rins_ins``' node with the analytic model's fix covariance.

Console script ``emulated_ins`` (``install/rins_tools/lib/rins_tools/emulated_ins``), or
``python -m rins_tools.emulated_ins``; what the orchestrator starts for the INS of a run.
Parameters, topics and exit status are those of :mod:`rins_ins.node` (the node is named
``ins``).

The INS package knows its measurements and its configuration, never the simulator
(``tests/test_architecture.py``). A real INS would be given the covariance of its solution
from its sensor specification; the emulated unit's specification is the scenario, so this
process injects :func:`covariance_model` into :class:`rins_ins.node.InsNode`: when the
latched ``/rins/scenario`` arrives the node calls it, and it builds the analytic model's
:class:`rins_analytic.covariance.CovarianceTracker` from the scenario's ``site``,
``turntable`` and ``imu`` sections (1-sigma keys and noise terms, never the drawn values)
with the node's ``ins.vertical``, and its ``vehicle`` section: on a ship the moving-base
dynamics, published at the last 1 s grid step (the tracker's ``on_grid``); with
``ins.alignment: gyrocompass`` seeded with the alignment filter's covariance
(:func:`rins_tools.alignment_seed.alignment_seed`). The batch engine builds the same
tracker from the same scenario (``rins_tools.batch_bag``), so run and batch publish the
same covariances.
"""
from __future__ import annotations

import functools
import sys
from collections.abc import Mapping

import yaml

from rins_analytic.covariance import CovarianceTracker
from rins_common.errors import UserError
from rins_common.ros_params import run_node
from rins_common.site import Site
from rins_imu_sim.config import ImuConfig
from rins_ins.config import InsConfig
from rins_ins.node import NODE_NAME, PARAMETERS, InsNode
from rins_kinematics.vehicle import Vehicle, VehicleConfig
from rins_turntable.config import TurntableConfig

from .alignment_seed import alignment_seed, navigation_start_ns


def covariance_model(scenario_yaml: str, config: InsConfig) -> CovarianceTracker | None:
    """The INS node's covariance model (``rins_ins.node.CovarianceModel``).

    Parameters
    ----------
    scenario_yaml : str
        The resolved scenario, as latched on ``/rins/scenario``.
    config : InsConfig
        The node's configuration (its ``vertical`` mode).

    Returns
    -------
    CovarianceTracker or None
        None when the scenario has no stochastic term (the fix covariance stays unknown).

    Raises
    ------
    UserError
        The text is not a YAML mapping, or a section does not validate.
    """
    try:
        data = yaml.safe_load(scenario_yaml) or {}
    except yaml.YAMLError as exc:
        raise UserError(f"the scenario is not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise UserError(f"the scenario is not a mapping of sections: {type(data).__name__}")
    # the vehicle's section too: on a ship the moving-base dynamics (as the batch bag)
    duration_s = data.get("duration_s", 86400.0)
    if not isinstance(duration_s, (int, float)) or isinstance(duration_s, bool) \
            or not duration_s > 0:
        raise UserError(f"the scenario's duration_s must be a positive number of seconds, "
                        f"got {duration_s!r}")
    tracker = CovarianceTracker.from_sections(data.get("site"), data.get("turntable"),
                                              data.get("imu"), config.vertical,
                                              vehicle=data.get("vehicle"),
                                              duration_s=float(duration_s))
    if config.gyrocompass:
        site = Site.from_dict(data.get("site"))
        vc = VehicleConfig.from_dict(data.get("vehicle"))
        imu = ImuConfig.from_dict(data.get("imu"))
        P0, S0, X0 = alignment_seed(site, TurntableConfig.from_dict(data.get("turntable")),
                                    config, imu, Vehicle(vc, site) if vc.moving else None,
                                    tuple(tracker.constants), tuple(tracker.coloured))
        tracker.seed(P0, navigation_start_ns(config, imu.rate_hz), S0, X0)
    return tracker if tracker.enabled else None


def main(args: list[str] | None = None) -> int:
    """Run the emulated unit's INS until shutdown; 2 on a bad parameter (one log line)."""
    make_node = functools.partial(InsNode, covariance_model=covariance_model)
    return run_node(make_node, NODE_NAME, PARAMETERS, args)


if __name__ == "__main__":
    sys.exit(main())
