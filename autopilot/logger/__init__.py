"""Flight logs (PX4's `logger` module): a streaming ULog writer and a MAVLink .tlog writer.

Both flush by wall clock (at least once a second by default), so a killed process leaves a
readable log up to its last flush; a failed write (disk full) stops the log, warned once, and
keeps what was written readable (coax_cli/logfile.py).
"""
from autopilot.logger.tlog import TlogWriter
from autopilot.logger.ulog import LogLevel, Topic, UlogWriter

__all__ = ["LogLevel", "TlogWriter", "Topic", "UlogWriter"]
