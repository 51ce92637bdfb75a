"""A MAVSDK client driven line by line through stdin, for tests/flight/test_several_gcs.py (a
process of its own: MAVSDK's blocking calls must not hold up the test's pymavlink clients, and
its executor threads may stay blocked at exit, so it ends with os._exit as the gcs_scripts do).

``python -m tests.flight.mavsdk_peer URL``, then one command per line, each answered by one
JSON line on stdout: ``upload LAT LON`` (a one-waypoint mission: {"upload": "ok"} or the
MissionRawError's text), ``download`` ({"items": [[command, x, y, z], ...]}), ``fly`` (take off
to 2 m and land: {"flown": true}), ``quit``."""
from __future__ import annotations

import asyncio
import json
import math
import os
import sys

from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync, MissionRawError
from pymavlink.dialects.v20 import common as mavlink

from gcs_scripts.common import connect, land, take_off, wait_healthy

M = mavlink


def say(**answer: object) -> None:
    print(json.dumps(answer), flush=True)


async def serve(url: str) -> None:
    v = await connect(url)
    await wait_healthy(v)
    raw = MissionRawAsync(v.system)
    say(ready=True)
    loop = asyncio.get_running_loop()
    while True:
        line = (await loop.run_in_executor(None, sys.stdin.readline)).split()
        if not line or line[0] == "quit":
            return
        if line[0] == "upload":
            item = MissionItem(seq=0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=M.MAV_CMD_NAV_WAYPOINT,
                               current=1, autocontinue=1, param1=0, param2=0.3, param3=0, param4=math.nan,
                               x=int(line[1]), y=int(line[2]), z=3.0, mission_type=M.MAV_MISSION_TYPE_MISSION)
            try:
                await raw.upload_mission([item])
                say(upload="ok")
            except MissionRawError as e:
                say(upload=str(e))
        elif line[0] == "download":
            say(items=[[i.command, i.x, i.y, round(i.z, 3)] for i in await raw.download_mission()])
        elif line[0] == "fly":
            await take_off(v, 2.0)
            await land(v)
            say(flown=True)


if __name__ == "__main__":
    try:
        asyncio.run(serve(sys.argv[1]))
    except Exception as e:  # noqa: BLE001 - reported to the test as a line
        say(error=f"{type(e).__name__}: {e}")
    sys.stdout.flush()
    os._exit(0)
