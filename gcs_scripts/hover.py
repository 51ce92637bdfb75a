"""Take off to --alt (m above home), hover --time T s (sim time), land: the paper's hover scenario.

    python gcs_scripts/hover.py --url udpin://0.0.0.0:14540 [--alt 2] [--time 20]

Prints progress lines (sim time, mode, NED position, altitude) and exits 0 once landed and
disarmed, non-zero on any failure or expired deadline (deadlines in sim time; see common.py).
"""
from __future__ import annotations

import argparse

from gcs_scripts import common


def parser() -> argparse.ArgumentParser:
    p = common.base_parser(__doc__)
    p.add_argument("--time", type=float, default=common.PAPER.hover_time,
                   help="s (sim) to hover (default %(default)g)")
    return p


async def run(args: argparse.Namespace) -> None:
    v = await common.ready(args)
    await common.take_off_hold_land(v, args.alt, args.time)


if __name__ == "__main__":
    common.main(run, parser())
