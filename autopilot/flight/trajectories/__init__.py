"""Reference trajectories for the coax SITL: flat outputs (position to snap, yaw).

World frame z-up (x east, y north), SI units; all times are absolute simulation
times in seconds. Everything here has update(t) -> FlatOutput (FlatOutputSource);
every trajectory but the Segment building block (which has t_end) also has
duration (time after which it is stationary, math.inf for Hover) and
tracking_start (Trajectory). The time-only ones (TimeTrajectory: all but
WaypointFollower) also have the vectorized sample(ts) -> FlatSamples that
update(t) is built on; Sampled evaluates it in chunks on a fixed-step time grid
for runners.
"""

from autopilot.flight.trajectories.flat_output import (
    FlatOutput,
    FlatOutputSource,
    FlatSamples,
    TimeTrajectory,
    Trajectory,
)
from autopilot.flight.trajectories.helix import Helix
from autopilot.flight.trajectories.hover import Hover
from autopilot.flight.trajectories.profiles import PEAK_RATE, ramped_progress, smooth_step
from autopilot.flight.trajectories.sampled import Sampled
from autopilot.flight.trajectories.segment import Segment
from autopilot.flight.trajectories.square import Square
from autopilot.flight.trajectories.takeoff import Takeoff
from autopilot.flight.trajectories.waypoint_follower import WaypointFollower

__all__ = [
    "PEAK_RATE",
    "FlatOutput",
    "FlatOutputSource",
    "FlatSamples",
    "Helix",
    "Hover",
    "Sampled",
    "Segment",
    "Square",
    "Takeoff",
    "TimeTrajectory",
    "Trajectory",
    "WaypointFollower",
    "ramped_progress",
    "smooth_step",
]
