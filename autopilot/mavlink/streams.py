"""Which telemetry a link sends when: PX4's default stream rates per link kind, changed by
SET_MESSAGE_INTERVAL. Rates are in simulation time."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

M = mavlink
# PX4's configure_streams_to_default (docs/px4-reference.md#stream-rates): "normal" for the GCS link,
# "onboard" for the API link; Hz. GPS_RAW_INT "unlimited" there: at the GPS rate (10 Hz) here.
GCS_RATES_HZ = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_ATTITUDE: 15.0, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0, M.MAVLINK_MSG_ID_ALTITUDE: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0, M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5, M.MAVLINK_MSG_ID_VFR_HUD: 4.0, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 0.5,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 1.0,
    M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 1.0, M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}
API_RATES_HZ = {
    **GCS_RATES_HZ,
    M.MAVLINK_MSG_ID_ATTITUDE: 100.0, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 10.0, M.MAVLINK_MSG_ID_ALTITUDE: 10.0, M.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0, M.MAVLINK_MSG_ID_VFR_HUD: 10.0, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10.0, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 10.0,
}


class Streams:
    """Per-message intervals (s, sim time) and next due times for one link."""

    def __init__(self, defaults_hz: dict[int, float], available: set[int]):
        self.available = available  # message ids that can be streamed (have a builder)
        self._default = {i: 1.0 / hz for i, hz in defaults_hz.items()}
        self.interval = dict(self._default)
        self._next: dict[int, float] = {}
        self._next_any = 0.0
        self.restart()

    def restart(self) -> None:
        """Every stream due at once, on a clock that starts again (a new flight's sim time)."""
        self._next = {i: 0.0 for i in self.interval}
        self._next_any = 0.0

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL: us > 0 sets, -1 stops, 0 restores the default. False if the
        message cannot be streamed (PX4 answers FAILED)."""
        if msg_id not in self.available or not math.isfinite(interval_us) or interval_us < -1:
            return False
        if interval_us == 0:
            if msg_id in self._default:
                self.interval[msg_id] = self._default[msg_id]
            else:
                self.interval.pop(msg_id, None)
        elif interval_us < 0:
            self.interval.pop(msg_id, None)
        else:
            self.interval[msg_id] = interval_us * 1e-6
        self._next[msg_id] = 0.0
        self._next_any = 0.0
        return True

    def interval_us(self, msg_id: int) -> int:
        """GET_MESSAGE_INTERVAL's answer: us, -1 if off."""
        i = self.interval.get(msg_id)
        return -1 if i is None else int(round(i * 1e6))

    def due(self, t: float) -> list[int]:
        """Message ids to send at sim time t (each at most once per its interval)."""
        if t < self._next_any:
            return []
        out = []
        for msg_id, interval in self.interval.items():
            nxt = self._next.get(msg_id, 0.0)
            if t >= nxt:
                out.append(msg_id)
                n = nxt + interval
                self._next[msg_id] = n if n > t else t + interval
        self._next_any = min((self._next[i] for i in self.interval), default=math.inf)
        return out
