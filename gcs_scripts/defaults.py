"""The paper's scenario numbers the scripts fly by default: the same numbers as
coax_sim.scenarios.ScenarioParams (tests/gcs_scripts/test_defaults.py keeps them equal), kept
here so that the scripts need nothing of the simulator. Metres, seconds, m/s; altitudes above
home."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperScenario:
    """The paper's takeoff, hover, helix and square (field names as in ScenarioParams)."""
    height: float = 2.0  # takeoff / hover / helix start / square altitude, m above home
    hover_time: float = 20.0  # hover: time held after the takeoff, s
    radius: float = 2.0  # helix, m
    period: float = 20.0  # helix, s per turn
    climb_rate: float = 0.1  # helix, m/s
    t_start: float = 15.0  # helix: start of the circle, s
    t_end: float = 60.0  # helix: end of the circle, s
    side: float = 4.0  # square, m
    speed: float = 0.5  # square, m/s

    @property
    def helix_span_s(self) -> float:
        """Duration of the paper's circle, s."""
        return self.t_end - self.t_start
