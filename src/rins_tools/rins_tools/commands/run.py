"""``./rins run``: the scenario through the ROS node graph in simulated time, recorded.

See :mod:`rins_tools.graph` for the process model and the flow control, and
docs/orchestrator.md for the options, the bag layout and the exit statuses.
"""
from __future__ import annotations

import argparse

from rins_common.timing import sample_index, sample_times_ns
from rins_common.units import NS

#: ``--speed`` of ``./rins run`` when not given: as fast as the graph goes.
DEFAULT_SPEED = None


def cmd_run(args: argparse.Namespace) -> int:
    from ..bag_storage import check_compression, check_space
    from ..foxglove_bridge import parse_address
    from ..graph.session import Session, execute, parse_speed, repo_root, resolve_bag_dir
    from ..graph.supervision import IMU, INS, TURNTABLE
    from ..scenario import load_scenario
    from ..summary import check_json_target

    scn = load_scenario(args.scenario, args.overrides, args.duration)
    speed = parse_speed(args.speed, DEFAULT_SPEED)
    compression = check_compression(args.compression)
    foxglove = parse_address(args.foxglove) if args.foxglove else None
    check_json_target(args.json)
    bag_dir = (None if args.no_record
               else resolve_bag_dir(args.bag, scn.name, repo_root(args.options)))
    end_ns = int(round(scn.duration_s * NS))
    n_imu = sample_index(scn.imu.rate_hz, end_ns)
    last_imu_ns = int(sample_times_ns(scn.imu.rate_hz, n_imu, n_imu + 1)[0]) if n_imu else 0
    if bag_dir is not None:
        check_space(bag_dir, n_imu, sample_index(scn.ins.output_rate_hz, end_ns), compression)
    session = Session(mode="run", scenario=scn, end_ns=end_ns, last_imu_ns=last_imu_ns,
                      n_imu=n_imu, speed=speed, bag_dir=bag_dir, json_path=args.json,
                      roles=(TURNTABLE, IMU, INS), compression=compression, foxglove=foxglove)
    return execute(session, args.options)
