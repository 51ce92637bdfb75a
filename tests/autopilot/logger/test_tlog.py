"""TlogWriter: pymavlink's mavutil reads back the packets, in order, with their timestamps."""
from __future__ import annotations

import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from autopilot.logger import TlogWriter
from tests.coax_cli.diskfull import fill_disk

T0_US = 1_700_000_000_000_000  # a UNIX time in µs, as QGC stamps


def _packets() -> list[tuple[int, mavlink.MAVLink_message]]:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    for i in range(20):
        if i % 5 == 0:
            msg = mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_COAXIAL, mavlink.MAV_AUTOPILOT_PX4,
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED, i, mavlink.MAV_STATE_ACTIVE, 3)
        else:
            msg = mavlink.MAVLink_attitude_message(10 * i, 0.01 * i, -0.02 * i, 0.5, 0.1, 0.2, 0.3)
        msg.pack(mav)
        out.append((T0_US + 20_000 * i + 7, msg))
    return out


def _read(path) -> list:
    log = mavutil.mavlink_connection(str(path))
    msgs = []
    while (msg := log.recv_match()) is not None:
        msgs.append(msg)
    log.close()
    return msgs


def _assert_same(got, sent) -> None:
    assert [m.get_type() for m in got] == [m.get_type() for _, m in sent]
    for msg, (t_us, orig) in zip(got, sent, strict=False):
        assert msg._timestamp == pytest.approx(t_us * 1e-6, abs=1e-6)
        assert msg.get_srcSystem() == 1
        for name in orig.get_fieldnames():
            assert getattr(msg, name) == pytest.approx(getattr(orig, name), rel=1e-6), name


def test_tlog_reads_back_with_mavutil(tmp_path):
    path = tmp_path / "gcs.tlog"
    sent = _packets()
    with TlogWriter(path) as tlog:
        for t_us, msg in sent:
            tlog.write(msg.get_msgbuf(), t_us)
    _assert_same(_read(path), sent)


def test_tlog_flushed_by_wall_clock(tmp_path):
    path = tmp_path / "live.tlog"
    sent = _packets()
    tlog = TlogWriter(path, flush_interval_s=0.2)
    for t_us, msg in sent:
        tlog.write(msg.get_msgbuf(), t_us)
    time.sleep(0.6)  # no flush() call: the background thread writes the file
    _assert_same(_read(path), sent)
    tlog.close()
    with pytest.raises(ValueError, match="closed"):
        tlog.write(sent[0][1].get_msgbuf(), T0_US)


def test_a_disk_that_fills_stops_the_tlog_and_keeps_what_was_written(tmp_path):
    path = tmp_path / "gcs.tlog"
    sent = _packets()
    told = []
    tlog = TlogWriter(path, flush_interval_s=60, on_write_error=told.append)
    room = sum(8 + len(m.get_msgbuf()) for _, m in sent[:12]) + 5  # 12 packets and a cut stamp
    fill_disk(tlog, room)
    for t_us, msg in sent:
        tlog.write(msg.get_msgbuf(), t_us)
    tlog.flush()
    for t_us, msg in sent:  # still taken, dropped
        tlog.write(msg.get_msgbuf(), t_us)
    tlog.close()
    assert told == ["Log gcs.tlog stopped: No space left on device"]
    _assert_same(_read(path), sent[:12])
