"""The land detector: is the vehicle on the ground? From the estimated height and speed."""
from __future__ import annotations

from autopilot.commander.config import CommanderConfig


class LandDetector:
    """On the ground: within a few cm of the resting height ``rest_height_m`` (m, W z-up) and at
    rest; disarmed, near the ground and nearly still (the thresholds of ``config``)."""

    def __init__(self, rest_height_m: float, config: CommanderConfig = CommanderConfig()):
        self.rest_height = rest_height_m
        self.config = config

    def landed(self, z: float, speed: float, armed: bool) -> bool:
        """z: height (m, W), speed: |velocity| (m/s)."""
        c = self.config
        if not armed:
            return z < self.rest_height + c.disarmed_height_m and speed < c.disarmed_speed
        return z < self.rest_height + c.landed_height_m and speed < c.landed_speed
