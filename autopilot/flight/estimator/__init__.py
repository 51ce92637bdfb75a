"""State estimation for the coax autopilot: an error-state EKF fusing IMU, GPS, baro and mag.

Frames: NED local (origin at `Home`), FRD body, quaternions [w, x, y, z] FRD -> NED (see
coax_model.frames). Design, tuning and the role of filterpy: docs/estimator.md.
"""
from autopilot.flight.estimator.config import EkfConfig
from autopilot.flight.estimator.ekf import Ekf
from autopilot.flight.estimator.status import EkfHealth, Estimate, Innovation, SensorHealth, SensorStatus

__all__ = ["Ekf", "EkfConfig", "EkfHealth", "Estimate", "Innovation", "SensorHealth", "SensorStatus"]
