"""Take off to --alt (m above home), hold --hold s (sim time), land: the paper's takeoff scenario.

    python gcs_scripts/takeoff.py --url udpin://0.0.0.0:14540 [--alt 2] [--hold 5]

Prints progress lines (sim time, mode, NED position, altitude) and exits 0 once landed and
disarmed, non-zero on any failure or expired deadline (deadlines in sim time; see common.py).
"""
from __future__ import annotations

import argparse

from gcs_scripts import common

HOLD_S = 5.0  # s at the altitude before landing, as coax_sim.scenarios' takeoff scenario


def parser() -> argparse.ArgumentParser:
    p = common.base_parser(__doc__)
    p.add_argument("--hold", type=float, default=HOLD_S, help="s (sim) at the altitude (default %(default)g)")
    return p


async def run(args: argparse.Namespace) -> None:
    v = await common.ready(args)
    await common.take_off_hold_land(v, args.alt, args.hold)


if __name__ == "__main__":
    common.main(run, parser())
