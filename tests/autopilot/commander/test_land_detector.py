"""The land detector: near the resting height and at rest; looser while disarmed."""
from autopilot.commander.config import CommanderConfig
from autopilot.commander.land_detector import LandDetector

REST = 0.2


def test_armed_needs_the_resting_height_and_rest():
    d = LandDetector(REST)
    assert d.landed(REST + 0.02, 0.01, armed=True)
    assert not d.landed(REST + 0.04, 0.01, armed=True)  # 4 cm up: a hover just above the ground
    assert not d.landed(REST, 0.1, armed=True)  # moving


def test_disarmed_tolerates_the_estimators_height_noise():
    d = LandDetector(REST)
    assert d.landed(REST + 0.1, 0.2, armed=False)
    assert not d.landed(REST + 0.5, 0.0, armed=False)  # dropped from the air
    assert not d.landed(REST, 0.5, armed=False)


def test_the_thresholds_are_the_configs():
    d = LandDetector(REST, CommanderConfig(landed_height_m=0.1, landed_speed=0.2))
    assert d.landed(REST + 0.08, 0.15, armed=True)
    d.config = CommanderConfig()
    assert not d.landed(REST + 0.08, 0.15, armed=True)
