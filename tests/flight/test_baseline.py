"""The same seed gives bit-identical flights: the four scenarios, truth and EKF, in one process
and split, against the record (tests/flight/baseline.py). On the recording CPU the digests of
the time series and every metric must be equal; numba compiles for the host, so elsewhere the
metrics must agree to 1e-9 (relative). Split flights are repeatable too: the simulator does not
advance before the autopilot's first reply (sitl/pacing.py)."""
from __future__ import annotations

import json
import math

import pytest

from tests.flight import baseline

RECORD = json.loads(baseline.RECORD.read_text())
FLIGHTS = [(s, e, m) for s in baseline.SCENARIOS for e in baseline.ESTIMATORS for m in baseline.MODES]


def _close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=False))
    return a == b


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "estimator", "mode"), FLIGHTS, ids=[baseline.key(*f) for f in FLIGHTS])
def test_flight_is_the_recorded_one(scenario, estimator, mode):
    recorded = RECORD["flights"][baseline.key(scenario, estimator, mode)]
    flown = baseline.fly_one(scenario, estimator, mode)
    assert set(flown["metrics"]) == set(recorded["metrics"])
    if RECORD["cpu"] == baseline.cpu_model():
        assert flown["metrics"] == recorded["metrics"]
        assert flown["digest"] == recorded["digest"]
    else:
        bad = [k for k, v in recorded["metrics"].items() if not _close(flown["metrics"][k], v)]
        assert not bad, {k: (flown["metrics"][k], recorded["metrics"][k]) for k in bad}
