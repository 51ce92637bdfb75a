"""Is the global position valid? PX4's commander decides it from the estimator's validity flag
and its horizontal accuracy eph, with hysteresis in level and time (``EstimatorChecks::
checkPosVelValidity``, docs/px4-reference.md#health-and-failsafes): valid once the flag is set
and eph below COM_POS_FS_EPH for PROBATION_S, invalid again when the flag drops or eph reaches
RELAX times COM_POS_FS_EPH. Times are sim seconds."""
from __future__ import annotations

import math

PROBATION_S = 1.0  # s of passing checks before an invalid position becomes valid
RELAX = 2.5  # a valid position stays valid up to this times the required accuracy


class PositionCheck:
    """The verdict, ``valid``, updated with each check (``update``)."""

    def __init__(self) -> None:
        self.valid = False
        self._last_fail = -math.inf  # s; a check that never failed needs no probation

    def update(self, t: float, data_valid: bool, eph_m: float, required_m: float) -> bool:
        """The verdict at t from the estimator's flag, its eph (m) and COM_POS_FS_EPH (m; < 0: any
        accuracy). The same inputs at the same t give the same verdict."""
        required = math.inf if required_m < 0 else required_m
        limit = required * RELAX if self.valid else required
        if data_valid and eph_m < limit:
            if not self.valid and t > self._last_fail + PROBATION_S:
                self.valid = True
        else:
            self.valid = False
            self._last_fail = t
        return self.valid
