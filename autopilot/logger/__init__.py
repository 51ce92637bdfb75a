"""Flight logs (PX4's `logger` module): a streaming ULog writer and a MAVLink .tlog writer.

Both flush by wall clock (at least once a second by default), so a killed process leaves a
readable log up to its last flush.
"""
from autopilot.logger.tlog import TlogWriter
from autopilot.logger.ulog import LogLevel, Topic, UlogWriter

__all__ = ["LogLevel", "TlogWriter", "Topic", "UlogWriter"]
