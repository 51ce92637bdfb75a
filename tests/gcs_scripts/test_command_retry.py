"""A command MAVSDK gave up on (TIMEOUT: all its retries lost on a lossy link) is sent again, up
to COMMAND_ATTEMPTS times; a refusal is not (no MAVSDK link: ``Drone.call`` stubbed)."""
import asyncio

import pytest

from gcs_scripts.common import COMMAND_ATTEMPTS, CommandTimeout, Drone, FlightError


def drone_answering(answers: list) -> tuple[Drone, list]:
    """A Drone whose ``call`` yields these answers in turn (an exception is raised)."""
    v = object.__new__(Drone)
    v.clock = type("Clock", (), {"now": 10.0})()
    sent: list = []

    async def call(request, what, sim_s=0.0):
        sent.append(await request)
        answer = answers.pop(0)
        if isinstance(answer, Exception):
            raise answer
        return answer
    v.call = call
    return v, sent


async def arm():
    return "ARM"


def test_a_timed_out_command_is_sent_again_and_a_refused_one_is_not(capsys):
    v, sent = drone_answering([CommandTimeout("arm failed: TIMEOUT"), "ok"])
    assert asyncio.run(v.command(arm, "arm")) == "ok" and sent == ["ARM", "ARM"]
    assert "arm: no answer (TIMEOUT), sending it again" in capsys.readouterr().out
    v, sent = drone_answering([FlightError("arm failed: DENIED")])
    with pytest.raises(FlightError, match="DENIED"):
        asyncio.run(v.command(arm, "arm"))
    assert sent == ["ARM"]
    v, sent = drone_answering([CommandTimeout("arm failed: TIMEOUT")] * COMMAND_ATTEMPTS)
    with pytest.raises(CommandTimeout):
        asyncio.run(v.command(arm, "arm"))
    assert len(sent) == COMMAND_ATTEMPTS == 3
