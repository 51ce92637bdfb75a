"""Fly the paper's square as a waypoint mission at --alt above home.

    python gcs_scripts/square.py --url udpin://0.0.0.0:14540 [--side 4] [--alt 2] [--speed 0.5]
        [--acceptance 0.3]

From above home: --side m east, north, west and south again (counter-clockwise seen from
above), stopping at each corner, at --speed m/s, at the heading the vehicle has on the ground.
The mission is uploaded before arming; then take off, fly it, land. Exits 0 once landed and
disarmed, non-zero on any failure or expired deadline (deadlines in sim time; see common.py).
"""
from __future__ import annotations

import argparse

from gcs_scripts import common
from gcs_scripts.geometry import Waypoint, square_corners


def parser() -> argparse.ArgumentParser:
    p = common.base_parser(__doc__)
    p.add_argument("--side", type=float, default=common.PAPER.side, help="m (default %(default)g)")
    p.add_argument("--speed", type=float, default=common.PAPER.speed, help="m/s (default %(default)g)")
    common.add_acceptance_arg(p)
    return p


async def run(args: argparse.Namespace) -> None:
    points = square_corners(args.side, Waypoint(0.0, 0.0, args.alt))
    v = await common.ready(args)
    await common.fly_mission(v, points, args.speed, args.acceptance, fly_through=False)


if __name__ == "__main__":
    common.main(run, parser())
