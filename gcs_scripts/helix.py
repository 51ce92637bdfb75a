"""Fly the paper's helix as a waypoint mission: an ascending circle from --alt above home.

    python gcs_scripts/helix.py --url udpin://0.0.0.0:14540 [--alt 2] [--radius 2] [--turns 2.25]
        [--climb 4.5] [--points-per-turn 12] [--speed 0.636] [--acceptance 0.3]

The circle starts above home, its centre --radius m west of it, counter-clockwise seen from
above; --climb m in total over --turns turns, at --speed m/s along the path (the defaults give
the paper's 20 s per turn and 0.1 m/s climb). Waypoints are fly-through, --points-per-turn per
turn, held at the heading the vehicle has on the ground. The mission is uploaded before arming;
then take off, fly it, land. Exits 0 once landed and disarmed, non-zero on any failure or
expired deadline (deadlines in sim time; see common.py).
"""
from __future__ import annotations

import argparse

from gcs_scripts import common
from gcs_scripts.geometry import HelixPath, Waypoint

POINTS_PER_TURN = 12  # 30 deg apart: 1.04 m legs on the paper's 2 m circle, 7 cm chord sag


def parser() -> argparse.ArgumentParser:
    p = common.base_parser(__doc__)
    common.add_helix_args(p)
    p.add_argument("--points-per-turn", type=int, default=POINTS_PER_TURN, help="(default %(default)d)")
    common.add_acceptance_arg(p)
    return p


def helix(args: argparse.Namespace) -> HelixPath:
    """The helix the arguments describe, starting above home at --alt."""
    return HelixPath(args.radius, args.turns, args.climb, Waypoint(0.0, 0.0, args.alt))


async def run(args: argparse.Namespace) -> None:
    points = helix(args).waypoints(args.points_per_turn)
    v = await common.ready(args)
    await common.fly_mission(v, points, args.speed, args.acceptance, fly_through=True)


if __name__ == "__main__":
    common.main(run, parser())
