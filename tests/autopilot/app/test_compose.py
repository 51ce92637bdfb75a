"""The MAVLink pilot's notices: a log writer's flusher thread reports a failed write through
``MavlinkPilot.notify``; the ground station gets it as a STATUSTEXT at the next step."""
from __future__ import annotations

import threading

from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.compose import MavlinkPilot, Vehicle
from autopilot.mavlink.link import API, GCS
from autopilot.mavlink.params import ParamStore
from tests.autopilot.app.test_new_flight import GcsLink
from tests.sitl.simhelpers import AF


def test_a_notice_from_another_thread_reaches_the_gcs_at_the_next_step():
    links = {GCS: GcsLink(), API: GcsLink()}
    pilot = MavlinkPilot(Vehicle(AF, ParamStore(path=None), estimator="truth"), links)
    text = "Log autopilot.ulg stopped: No space left on device"
    flusher = threading.Thread(target=pilot.notify, args=(mavlink.MAV_SEVERITY_WARNING, text))
    flusher.start()
    flusher.join()
    assert (mavlink.MAV_SEVERITY_WARNING, text) not in links[GCS].texts()  # nothing leaves between steps
    pilot.step(0.0, [])
    assert (mavlink.MAV_SEVERITY_WARNING, text) in links[GCS].texts()
