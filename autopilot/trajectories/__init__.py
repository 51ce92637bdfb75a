"""Reference trajectories for the coax SITL: flat outputs (position to snap, yaw).

World frame z-up (x east, y north), SI units; all times are absolute simulation
times in seconds. Every trajectory has update(t) -> FlatOutput, duration (time
after which it is stationary, math.inf for Hover) and tracking_start. The
time-only ones (TimeTrajectory: all but WaypointFollower) also have the
vectorized sample(ts) -> FlatSamples that update(t) is built on; Sampled
evaluates it in chunks on a fixed-step time grid for runners.
"""

from .flat_output import FlatOutput, FlatSamples, TimeTrajectory, Trajectory
from .helix import Helix
from .hover import Hover
from .profiles import PEAK_RATE, ramped_progress, smooth_step
from .sampled import Sampled
from .segment import Segment
from .square import Square
from .takeoff import Takeoff
from .waypoint_follower import WaypointFollower

__all__ = [
    "PEAK_RATE",
    "FlatOutput",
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
