"""``./rins replay BAG``: a recorded bag's IMU, gimbal and truth into a fresh INS node.

The INS gets the parameters of the bag's stored scenario, with ``--set ins.KEY=VALUE``
overrides (only ``ins.*`` keys: the IMU and gimbal data are fixed by the bag). The replay
is recorded to a new bag (default ``bags/<scenario>-replay-<UTC time>``). With unchanged
parameters the replayed ``/rins/ins/error`` equals the original: the pipeline is
deterministic.
"""
from __future__ import annotations

import argparse
from typing import Any

import yaml

from rins_common.errors import UserError


def replay_scenario(stored_yaml: str | None, bag_path: str, sets: list[str]) -> Any:
    """The scenario of a replay: the bag's stored one with ``ins.*`` overrides."""
    from rins_common.config import set_dotted

    from ..scenario import from_dict, parse_set

    if not stored_yaml:
        raise UserError(f"bag {bag_path!r} has no /rins/scenario (the resolved scenario a "
                        "run stores); cannot configure the INS for a replay")
    try:
        data = yaml.safe_load(stored_yaml) or {}
    except yaml.YAMLError as exc:
        raise UserError(f"bag {bag_path!r}: its /rins/scenario is not valid YAML "
                        f"({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise UserError(f"bag {bag_path!r}: its /rins/scenario is not a mapping")
    name = str(data.pop("name", None) or "replay")
    for item in sets:
        key = item.split("=", 1)[0].strip()
        if not key.startswith("ins."):
            raise UserError(f"--set {key}: only ins.* keys can change in a replay (the IMU, "
                            "gimbal and site data are fixed by the bag); e.g. "
                            "--set ins.nav_frame=vehicle")
        k, value = parse_set(item)
        set_dotted(data, k, value)
    return from_dict(name, data)


def cmd_replay(args: argparse.Namespace) -> int:
    from rins_common import topics as T

    from .. import bag as B
    from ..bag_storage import check_compression, check_space
    from ..graph.session import Session, execute, parse_speed, repo_root, resolve_bag_dir
    from ..graph.supervision import INS
    from ..player import Player
    from ..summary import check_json_target

    speed = parse_speed(args.speed, None)
    compression = check_compression(args.compression)
    check_json_target(args.json)
    bag = B.Bag(args.bag)
    scn = replay_scenario(bag.scenario_yaml(), args.bag, list(args.overrides))
    player = Player(bag)
    out = resolve_bag_dir(args.out_bag, f"{scn.name}-replay", repo_root(args.options))
    if out.resolve() == bag.path.resolve():
        raise UserError("--bag: the replay cannot be recorded into the bag it replays")
    check_space(out, player.n_imu, bag.count(T.INS_FIX), compression)
    session = Session(mode="replay", scenario=scn, end_ns=player.end_ns,
                      last_imu_ns=player.last_imu_ns, n_imu=player.n_imu, speed=speed,
                      bag_dir=out, json_path=args.json, roles=(INS,), player=player,
                      compression=compression)
    try:
        return execute(session, args.options)
    finally:
        bag.close()
