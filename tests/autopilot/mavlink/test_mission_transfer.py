"""Mission protocol core (autopilot.mavlink.mission_transfer): PX4's upload, download, clear and set
current for mission, fence and rally, with atomic uploads. Every message crosses the wire (packed
by its sender, parsed by the receiver), as between a GCS and the vehicle."""
import dataclasses
import math

import pytest

from autopilot.mavlink import mission_transfer as mt
from autopilot.navigator.mission_item import FENCE, MISSION, RALLY, MissionItemInt
from coax_link.wire import new_mavlink, pack

VEHICLE = (1, 1)
GCS = (245, 190)  # MAVSDK's ids
OTHER = (255, 190)  # a second GCS
NAN = float("nan")
LAT, LON = 473977419, 85455938  # degE7


def wp(seq, dx=0, hold=0.0, radius=3.0, yaw=NAN, current=0, frame=3, z=10.0):
    return MissionItemInt(seq, frame, mt.NAV_WAYPOINT, hold, radius, 0.0, yaw, LAT + dx, LON, z, current)


def speed(seq, v=5.0):
    return MissionItemInt(seq, 2, mt.DO_CHANGE_SPEED, 1.0, v, -1.0, 0.0, 0, 0, NAN)


# 4 waypoints in frame 3, each followed by DO_CHANGE_SPEED in frame 2, current = 1 on the first
MAVSDK_MISSION = tuple(item for k in range(4) for item in (wp(2 * k, dx=1000 * k, current=int(k == 0)),
                                                          speed(2 * k + 1, 2.0 + k)))
OLD = (MissionItemInt(0, 3, mt.NAV_TAKEOFF, z=5.0, current=1), MissionItemInt(1, 3, mt.NAV_LAND))


def key(item):
    """An item's fields with NaN made comparable."""
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in dataclasses.astuple(item))


def keys(items):
    return [key(i) for i in items]


class Link:
    """The vehicle's MissionProtocol behind a wire; GCS-side encoders per sender."""

    def __init__(self, max_items=500):
        self.store = mt.MissionStore()
        self.store.replace(MISSION, OLD)
        self.changes, self.set_current = [], []
        self.proto = mt.MissionProtocol(self.store, new_mavlink(*VEHICLE), max_items,
                                        on_change=lambda mtype, items: self.changes.append((mtype, items)),
                                        on_set_current=lambda seq: self.set_current.append(seq) or True)
        self._gcs = {}
        self._vehicle = new_mavlink(*VEHICLE)  # packs the replies (its own sequence numbers)

    def mav(self, sender=GCS):
        return self._gcs.setdefault(sender, new_mavlink(*sender))

    def _replies(self, out, sender=None):
        parsed = []
        for msg, dest in out:
            if sender is not None:
                assert dest == sender
            if hasattr(msg, "target_system"):
                assert (msg.target_system, msg.target_component) == dest
            (back,) = new_mavlink(*dest).parse_buffer(pack(self._vehicle, msg))
            parsed.append(back)
        return parsed

    def send(self, msg, t=0.0, sender=GCS):
        """Replies to msg (built by the sender's encoder), all addressed to the sender."""
        (rx,) = self._vehicle.parse_buffer(pack(self.mav(sender), msg))
        return self._replies(self.proto.handle(rx, t, sender), sender)

    def poll(self, t):
        return self._replies(self.proto.poll(t))

    # GCS-side messages (target = the vehicle)
    def count(self, n, mission_type=MISSION, sender=GCS):
        return self.mav(sender).mission_count_encode(*VEHICLE, n, mission_type)

    def item_int(self, i, sender=GCS, target=VEHICLE):
        return self.mav(sender).mission_item_int_encode(*target, i.seq, i.frame, i.command, i.current,
                                                        i.autocontinue, i.param1, i.param2, i.param3, i.param4,
                                                        i.x, i.y, i.z, i.mission_type)

    def upload(self, items, mission_type=MISSION, t=0.0, sender=GCS):
        """Upload as a GCS does; returns every reply (one list per message sent)."""
        replies = [self.send(self.count(len(items), mission_type, sender), t, sender)]
        for i in items:
            replies.append(self.send(self.item_int(i, sender), t, sender))
        return replies

    def download(self, mission_type=MISSION, sender=GCS, legacy=False):
        """Download as a GCS does (no final ACK, like MAVProxy's wp list); returns the item messages."""
        (count,) = self.send(self.mav(sender).mission_request_list_encode(*VEHICLE, mission_type), sender=sender)
        assert (brief(count), count.mission_type) == (("MISSION_COUNT", count.count), mission_type)
        request = self.mav(sender).mission_request_encode if legacy else self.mav(sender).mission_request_int_encode
        msgs = [self.send(request(*VEHICLE, seq, mission_type), sender=sender) for seq in range(count.count)]
        assert all(len(m) == 1 for m in msgs)
        return [m[0] for m in msgs]

    def old_intact(self):
        return (self.store.items(MISSION) == OLD and self.store.opaque_id(MISSION) == mt.opaque_id(OLD)
                and self.changes == [] and not self.proto.uploading)


def brief(msg):
    """(type, the field that matters) of a vehicle reply."""
    name = msg.get_type()
    field = {"MISSION_REQUEST_INT": "seq", "MISSION_ACK": "type", "MISSION_COUNT": "count", "STATUSTEXT": "text"}
    return name, getattr(msg, field[name])


def briefs(replies):
    return [brief(m) for m in replies]


def ack(result):
    return [("MISSION_ACK", result)]


def req(seq):
    return [("MISSION_REQUEST_INT", seq)]


@pytest.fixture
def link():
    return Link()


# --- upload and download -------------------------------------------------------------------------
def test_mavsdk_upload_requests_in_order_then_replaces_the_mission(link):
    old_id = link.store.opaque_id(MISSION)
    replies = link.upload(MAVSDK_MISSION)
    assert [briefs(r) for r in replies] == [req(s) for s in range(8)] + [ack(mt.ACCEPTED)]
    assert all(m.mission_type == MISSION for r in replies for m in r)
    assert keys(link.store.items(MISSION)) == keys(MAVSDK_MISSION)
    new_id = link.store.opaque_id(MISSION)
    assert new_id == mt.opaque_id(MAVSDK_MISSION) and new_id not in (0, old_id)
    assert [(t, keys(items)) for t, items in link.changes] == [(MISSION, keys(MAVSDK_MISSION))]
    assert not link.proto.uploading


def test_download_returns_identical_items_and_needs_no_ack(link):
    link.upload(MAVSDK_MISSION)
    msgs = link.download()
    assert {m.get_type() for m in msgs} == {"MISSION_ITEM_INT"}
    assert keys(mt.item_from_message(m) for m in msgs) == keys(MAVSDK_MISSION)
    # no ACK was sent: another GCS can still upload right away
    assert briefs(link.upload(OLD, sender=OTHER)[-1]) == ack(mt.ACCEPTED)
    assert link.send(link.mav().mission_ack_encode(*VEHICLE, mt.ACCEPTED, MISSION)) == []  # a late ACK: ignored


def test_download_of_a_seq_out_of_range_is_invalid_sequence(link):
    assert briefs(link.send(link.mav().mission_request_int_encode(*VEHICLE, 2, MISSION))) == ack(mt.INVALID_SEQUENCE)
    assert briefs(link.send(link.mav().mission_request_int_encode(*VEHICLE, 0, RALLY))) == ack(mt.INVALID_SEQUENCE)


FENCE_ITEMS = tuple(MissionItemInt(s, 0, mt.FENCE_POLYGON_INCLUSION, 4.0, x=LAT + dx, y=LON + dy, mission_type=FENCE)
                    for s, (dx, dy) in enumerate([(0, 0), (0, 2000), (2000, 2000), (2000, 0)])) + (
    MissionItemInt(4, 0, mt.FENCE_CIRCLE_EXCLUSION, 15.0, x=LAT + 1000, y=LON + 1000, mission_type=FENCE),
    MissionItemInt(5, 0, mt.FENCE_RETURN_POINT, x=LAT, y=LON, z=488.0, mission_type=FENCE))
RALLY_ITEMS = (MissionItemInt(0, 3, mt.RALLY_POINT, x=LAT + 500, y=LON, z=20.0, mission_type=RALLY),
               MissionItemInt(1, 6, mt.RALLY_POINT, x=LAT, y=LON + 500, z=20.0, mission_type=RALLY))


@pytest.mark.parametrize("mission_type, items", [(FENCE, FENCE_ITEMS), (RALLY, RALLY_ITEMS)])
def test_fence_and_rally_round_trip(link, mission_type, items):
    replies = link.upload(items, mission_type)
    assert [briefs(r) for r in replies] == [req(s) for s in range(len(items))] + [ack(mt.ACCEPTED)]
    assert all(m.mission_type == mission_type for r in replies for m in r)
    assert link.store.items(mission_type) == items and link.store.opaque_id(mission_type) == mt.opaque_id(items)
    assert link.changes == [(mission_type, items)]
    assert link.store.items(MISSION) == OLD
    assert tuple(mt.item_from_message(m) for m in link.download(mission_type)) == items


def test_legacy_mission_item_upload_and_download(link):
    g = link.mav()
    link.send(link.count(2))
    reply = link.send(g.mission_item_encode(*VEHICLE, 0, 6, mt.NAV_WAYPOINT, 1, 1, 0, 2, 0, NAN, 47.3977419,
                                            -8.5455938, 12.5))
    assert briefs(reply) == req(1)
    reply = link.send(g.mission_item_encode(*VEHICLE, 1, 2, mt.DO_CHANGE_SPEED, 0, 1, 1, 4, -1, 0, 0, 0, NAN))
    assert briefs(reply) == ack(mt.ACCEPTED)
    w, s = link.store.items(MISSION)
    # float32 on the wire: 47.3977419 -> 47.3977432, -8.5455938 -> -8.5455942; stored as degE7
    assert (w.frame, w.command, w.x, w.y, w.z, w.param1) == (6, mt.NAV_WAYPOINT, 473977432, -85455942, 12.5, 0.0)
    assert (s.frame, s.command, s.param2, s.x, s.y) == (2, mt.DO_CHANGE_SPEED, 4.0, 0, 0)
    w_msg, s_msg = link.download(legacy=True)
    assert w_msg.get_type() == "MISSION_ITEM" and w_msg.x == pytest.approx(47.3977432, abs=1e-6)
    assert w_msg.y == pytest.approx(-8.5455942, abs=1e-6) and (s_msg.param2, s_msg.x) == (4.0, 0.0)


# --- validation ------------------------------------------------------------------------------------
BAD = {
    "unsupported command": (MissionItemInt(0, 3, 31, z=10.0), mt.UNSUPPORTED),  # NAV_LOITER_TO_ALT
    "DO_SET_SERVO": (MissionItemInt(0, 2, 183), mt.UNSUPPORTED),
    "waypoint in LOCAL_NED": (wp(0, frame=1), mt.UNSUPPORTED_FRAME),
    "waypoint in MISSION frame": (wp(0, frame=2), mt.UNSUPPORTED_FRAME),
    "takeoff in MISSION frame": (MissionItemInt(0, 2, mt.NAV_TAKEOFF, z=5.0), mt.UNSUPPORTED_FRAME),
    "speed in a global frame": (dataclasses.replace(speed(0), frame=3), mt.UNSUPPORTED_FRAME),
    "latitude > 90": (dataclasses.replace(wp(0), x=900_000_001), mt.INVALID_PARAM5),
    "longitude < -180": (dataclasses.replace(wp(0), y=-1_800_000_001), mt.INVALID_PARAM6),
    "land latitude < -90": (MissionItemInt(0, 3, mt.NAV_LAND, x=-900_000_001), mt.INVALID_PARAM5),
    "altitude NaN": (wp(0, z=NAN), mt.INVALID_PARAM7),
    "takeoff altitude inf": (MissionItemInt(0, 3, mt.NAV_TAKEOFF, z=math.inf), mt.INVALID_PARAM7),
    "negative hold": (wp(0, hold=-1.0), mt.INVALID_PARAM1),
    "infinite hold": (wp(0, hold=math.inf), mt.INVALID_PARAM1),
    "negative loiter time": (MissionItemInt(0, 3, mt.NAV_LOITER_TIME, -5.0, z=10.0), mt.INVALID_PARAM1),
    "negative delay": (MissionItemInt(0, 2, mt.NAV_DELAY, -2.0), mt.INVALID_PARAM1),
    "negative acceptance radius": (wp(0, radius=-1.0), mt.INVALID_PARAM2),
    "speed 0": (speed(0, 0.0), mt.INVALID_PARAM2),
    "speed -2": (speed(0, -2.0), mt.INVALID_PARAM2),
    "speed NaN": (speed(0, NAN), mt.INVALID_PARAM2),
    "jump to negative seq": (MissionItemInt(0, 2, mt.DO_JUMP, -1.0, 1.0), mt.INVALID_PARAM1),
    "jump to seq 0.5": (MissionItemInt(0, 2, mt.DO_JUMP, 0.5, 1.0), mt.INVALID_PARAM1),
    "jump repeat -2": (MissionItemInt(0, 2, mt.DO_JUMP, 0.0, -2.0), mt.INVALID_PARAM2),
    "polygon of 2 vertices": (MissionItemInt(0, 0, mt.FENCE_POLYGON_EXCLUSION, 2.0, mission_type=FENCE),
                              mt.INVALID_PARAM1),
    "circle of radius 0": (MissionItemInt(0, 0, mt.FENCE_CIRCLE_INCLUSION, 0.0, mission_type=FENCE), mt.INVALID_PARAM1),
    "waypoint as fence": (dataclasses.replace(wp(0), mission_type=FENCE), mt.UNSUPPORTED),
    "rally latitude": (MissionItemInt(0, 3, mt.RALLY_POINT, x=910_000_000, mission_type=RALLY), mt.INVALID_PARAM5),
    "rally point as mission": (MissionItemInt(0, 3, mt.RALLY_POINT), mt.UNSUPPORTED),
}


FIRST_GOOD = {MISSION: wp(0), FENCE: dataclasses.replace(FENCE_ITEMS[5], seq=0), RALLY: RALLY_ITEMS[0]}


@pytest.mark.parametrize("name", BAD)
def test_bad_item_gets_its_result_and_leaves_the_old_list(link, name):
    bad, result = BAD[name]
    assert mt.validate(bad) == result
    good = FIRST_GOOD[bad.mission_type]
    items = (good, dataclasses.replace(bad, seq=1), dataclasses.replace(good, seq=2))
    replies = link.upload(items, bad.mission_type)
    assert [briefs(r) for r in replies[:3]] == [req(0), req(1), ack(result)]
    assert all(m.mission_type == bad.mission_type for m in replies[2])
    assert briefs(replies[3]) == ack(mt.ERROR)  # the transfer is over: seq 2 belongs to none
    assert link.old_intact() and link.store.items(FENCE) == link.store.items(RALLY) == ()


GOOD = {
    "waypoint at 0, 0": dataclasses.replace(wp(0), x=0, y=0),
    "fly-through, default radius": wp(0, hold=0.0, radius=0.0),
    "land here": MissionItemInt(0, 3, mt.NAV_LAND),
    "takeoff here": MissionItemInt(0, 6, mt.NAV_TAKEOFF, z=5.0),
    "loiter here": MissionItemInt(0, 0, mt.NAV_LOITER_TIME, 10.0, z=5.0),
    "RTL in MISSION frame": MissionItemInt(0, 2, mt.NAV_RETURN_TO_LAUNCH),
    "RTL in frame 3": MissionItemInt(0, 3, mt.NAV_RETURN_TO_LAUNCH, z=NAN),
    "delay in MISSION frame": MissionItemInt(0, 2, mt.NAV_DELAY, 3.0),
    "speed no change": speed(0, -1.0),
    "speed in frame 0": dataclasses.replace(speed(0), frame=0),
    "jump forever": MissionItemInt(0, 2, mt.DO_JUMP, 0.0, -1.0),
    "terrain frames": wp(0, frame=10),
}


@pytest.mark.parametrize("name", GOOD)
def test_valid_edge_cases_are_accepted(name):
    item = GOOD[name]
    assert mt.validate(item) == mt.ACCEPTED and mt.validate_items([item]) == mt.ACCEPTED


@pytest.mark.parametrize("mission_type, items", [
    (MISSION, (wp(0), wp(1), MissionItemInt(2, 2, mt.DO_JUMP, 3.0, 1.0))),  # target beyond the list
    (FENCE, FENCE_ITEMS[1:]),  # a 4-vertex polygon with 3 vertices
    (FENCE, FENCE_ITEMS[:2] + (dataclasses.replace(FENCE_ITEMS[2], param1=3.0),) + FENCE_ITEMS[3:]),
])
def test_cross_item_checks_reject_the_whole_list_at_the_end(link, mission_type, items):
    items = tuple(dataclasses.replace(i, seq=s) for s, i in enumerate(items))
    assert mt.validate_items(items) == mt.INVALID_PARAM1
    replies = link.upload(items, mission_type)
    assert [briefs(r) for r in replies] == [req(s) for s in range(len(items))] + [ack(mt.INVALID_PARAM1)]
    assert link.old_intact() and link.store.items(FENCE) == ()


# --- timing, interference, sequence errors ------------------------------------------------------
def test_timeout_half_way_rerequests_then_aborts(link):
    t0 = 100.0
    assert briefs(link.send(link.count(3), t0)) == req(0)
    assert briefs(link.send(link.item_int(wp(0)), t0 + 0.2)) == req(1)
    t = t0 + 0.2  # the last item
    assert link.poll(t + 0.4) == []
    assert briefs(link.poll(t + 0.6)) == req(1)
    assert link.poll(t + 1.0) == []
    assert briefs(link.poll(t + 1.15)) == req(1)
    assert briefs(link.poll(t + 4.9)) == req(1)
    aborted = link.poll(t + 5.1)
    assert briefs(aborted) == [("MISSION_ACK", mt.ERROR), ("STATUSTEXT", "Operation timeout")]
    assert aborted[1].severity == 4  # MAV_SEVERITY_WARNING
    assert link.old_intact() and link.poll(t + 6.0) == []
    assert briefs(link.send(link.item_int(wp(1)), t + 6.1)) == ack(mt.ERROR)  # too late
    assert link.old_intact()


def test_a_second_gcs_gets_error_and_the_first_upload_completes(link):
    items = (wp(0, current=1), speed(1), wp(2))
    link.send(link.count(3))
    link.send(link.item_int(items[0]))
    o = link.mav(OTHER)
    intrusions = [link.count(1, sender=OTHER), link.item_int(wp(1), sender=OTHER),
                  o.mission_request_list_encode(*VEHICLE, MISSION), o.mission_request_int_encode(*VEHICLE, 0, MISSION),
                  o.mission_clear_all_encode(*VEHICLE, MISSION), o.mission_count_encode(*VEHICLE, 0, MISSION)]
    for msg in intrusions:
        assert briefs(link.send(msg, sender=OTHER)) == ack(mt.ERROR)
    assert link.send(o.mission_ack_encode(*VEHICLE, mt.ERROR, MISSION), sender=OTHER) == []  # cancels nothing
    assert link.proto.uploading and link.store.items(MISSION) == OLD and link.changes == []
    assert briefs(link.send(link.item_int(items[1]))) == req(2)
    assert briefs(link.send(link.item_int(items[2]))) == ack(mt.ACCEPTED)
    assert keys(link.store.items(MISSION)) == keys(items)
    assert len(link.download(sender=OTHER)) == 3  # free again


def test_stale_items_are_ignored_and_the_upload_goes_on(link):
    """A duplicated or late item (seq below the expected one) is not stored and not answered: the
    re-request timer covers a loss, and each extra MISSION_REQUEST spends one of MAVSDK's 5 retries
    of that item. Before: seq - 1 got a re-request, and an older one aborted with INVALID_SEQUENCE
    (a duplicate overtaken by the next item on a reordering link)."""
    link.send(link.count(3))
    assert briefs(link.send(link.item_int(wp(0)))) == req(1)
    assert link.send(link.item_int(wp(0, dx=5))) == []  # seq 0 again: not stored
    assert briefs(link.send(link.item_int(wp(1)))) == req(2)
    assert link.send(link.item_int(wp(0, dx=6))) == []  # two behind: a late duplicate
    assert briefs(link.send(link.item_int(wp(2)))) == ack(mt.ACCEPTED)
    assert keys(link.store.items(MISSION)) == keys([wp(0), wp(1), wp(2)])


def test_the_final_ack_is_repeated_and_a_repeated_final_item_gets_it_again(link):
    """MAVSDK never re-sends the last item: a lost final ACK failed its upload (Timeout after 5 x
    0.5 s wall); QGC-like clients re-send the last item instead, which got ERROR before."""
    t = 10.0
    replies = link.upload((wp(0, current=1), wp(1)), t=t)
    assert briefs(replies[-1]) == ack(mt.ACCEPTED)
    assert briefs(link.poll(t)) == ack(mt.ACCEPTED)  # in the same vehicle step
    assert briefs(link.poll(t + 0.004)) == ack(mt.ACCEPTED)
    assert link.poll(t + 0.008) == [] and link.poll(t + 10.0) == []  # FINAL_ACK_REPEATS = 2
    assert briefs(link.send(link.item_int(wp(1)), t + 11.0)) == ack(mt.ACCEPTED)  # the last item again
    assert link.send(link.item_int(wp(0)), t + 11.0) == []  # a stale one: would end the client's next transfer
    assert briefs(link.send(link.item_int(wp(1)), t + 11.0, sender=OTHER)) == ack(mt.ERROR)  # not its upload
    assert len(link.changes) == 1  # stored once


def test_a_new_count_stops_the_repeats_of_a_refusal(link):
    t = 10.0
    jump_out = MissionItemInt(1, 2, mt.DO_JUMP, 5.0, 1.0, 0.0, 0.0, 0, 0, 0.0)  # to seq 5 of 2: refused at the end
    replies = link.upload((wp(0, current=1), jump_out), t=t)
    assert briefs(replies[-1]) == ack(mt.INVALID_PARAM1)
    assert briefs(link.send(link.count(1), t)) == req(0)
    assert briefs(link.poll(t + mt.RETRY_S)) == req(0)  # only the new upload's timer
    assert link.store.items(MISSION) == OLD and link.changes == []


def test_out_of_order_item_is_invalid_sequence(link):
    link.send(link.count(3))
    link.send(link.item_int(wp(0)))
    assert briefs(link.send(link.item_int(wp(2)))) == ack(mt.INVALID_SEQUENCE)
    assert link.old_intact()


def test_a_new_count_from_the_same_gcs_restarts_its_upload(link):
    link.send(link.count(3))
    link.send(link.item_int(wp(0)))
    assert briefs(link.send(link.count(1))) == req(0)
    assert briefs(link.send(link.item_int(wp(0, dx=7)))) == ack(mt.ACCEPTED)
    assert keys(link.store.items(MISSION)) == keys([wp(0, dx=7)])


def test_the_gcs_ack_cancels_its_upload(link):
    link.send(link.count(3))
    link.send(link.item_int(wp(0)))
    assert link.send(link.mav().mission_ack_encode(*VEHICLE, mt.mavlink.MAV_MISSION_OPERATION_CANCELLED, MISSION)) == []
    assert link.old_intact() and link.poll(10.0) == []
    assert link.send(link.mav().mission_ack_encode(*VEHICLE, mt.ACCEPTED, 7)) == []  # an ACK is never answered


def test_item_for_another_list_mid_upload_is_error_and_the_upload_goes_on(link):
    link.send(link.count(2))
    link.send(link.item_int(wp(0)))
    assert briefs(link.send(link.item_int(RALLY_ITEMS[1]))) == ack(mt.ERROR)
    assert briefs(link.send(link.item_int(wp(1)))) == ack(mt.ACCEPTED)


# --- clear, limits, targets, set current ------------------------------------------------------------
def test_clear_all_and_count_zero_clear(link):
    reply = link.send(link.mav().mission_clear_all_encode(*VEHICLE, MISSION))
    assert briefs(reply) == ack(mt.ACCEPTED) and reply[0].mission_type == MISSION
    assert link.store.items(MISSION) == () and link.store.opaque_id(MISSION) == 0
    assert link.changes == [(MISSION, ())]
    link.upload(RALLY_ITEMS, RALLY)
    assert briefs(link.send(link.count(0, RALLY))) == ack(mt.ACCEPTED)
    assert link.store.items(RALLY) == () and link.changes[-1] == (RALLY, ())


def test_clear_all_types(link):
    link.upload(FENCE_ITEMS, FENCE)
    reply = link.send(link.mav().mission_clear_all_encode(*VEHICLE, mt.MISSION_TYPE_ALL))
    assert briefs(reply) == ack(mt.ACCEPTED) and reply[0].mission_type == mt.MISSION_TYPE_ALL
    assert all(link.store.items(t) == () for t in (MISSION, FENCE, RALLY))
    assert link.changes[1:] == [(MISSION, ()), (FENCE, ()), (RALLY, ())]


def test_count_too_large_is_no_space(link):
    assert briefs(link.send(link.count(501))) == ack(mt.NO_SPACE)
    assert link.old_intact()
    assert briefs(link.send(link.count(500))) == req(0)


def test_unknown_mission_type_is_unsupported_and_keeps_state(link):
    link.send(link.count(2))
    link.send(link.item_int(wp(0)))
    reply = link.send(link.count(3, mission_type=7))
    assert briefs(reply) == ack(mt.UNSUPPORTED) and reply[0].mission_type == 7
    assert briefs(link.send(link.item_int(wp(1)))) == ack(mt.ACCEPTED)


@pytest.mark.parametrize("target", [(2, 1), (1, 2), (1, 50), (255, 0)])
def test_wrong_target_is_dropped(link, target):
    g = link.mav()
    link.send(link.count(2))
    for msg in [g.mission_count_encode(*target, 1, MISSION), link.item_int(wp(0), target=target),
                g.mission_clear_all_encode(*target, MISSION), g.mission_request_list_encode(*target, MISSION),
                g.mission_set_current_encode(*target, 0)]:
        assert link.send(msg) == []
    assert link.store.items(MISSION) == OLD and link.set_current == []
    assert briefs(link.send(link.item_int(wp(0)))) == req(1)  # the upload was not touched


@pytest.mark.parametrize("target", [(0, 0), (1, 0), (0, 1), (1, 190)])
def test_broadcast_and_planner_targets_are_accepted(link, target):
    assert briefs(link.send(link.mav().mission_request_list_encode(*target, MISSION))) == [("MISSION_COUNT", 2)]


def test_other_messages_are_dropped(link):
    g = link.mav()
    assert link.send(g.heartbeat_encode(6, 8, 0, 0, 0)) == []
    assert link.send(g.mission_current_encode(0, 2, 0, 0)) == []
    assert link.proto.handle(mt.mavlink.MAVLink_bad_data(b"\xfd\x09", "bad"), 0.0, GCS) == []
    assert link.old_intact()


def test_set_current(link):
    assert link.send(link.mav().mission_set_current_encode(*VEHICLE, 1)) == []
    assert link.set_current == [1]
    reply = link.send(link.mav().mission_set_current_encode(*VEHICLE, 2))
    assert [(m.get_type(), m.severity, m.text) for m in reply] == [("STATUSTEXT", 4,
                                                                      "Mission item 2 out of range (count 2)")]
    link.send(link.count(2))
    assert briefs(link.send(link.mav().mission_set_current_encode(*VEHICLE, 0))) == [
        ("STATUSTEXT", "Mission set current ignored: busy")]
    assert link.set_current == [1]


def test_opaque_id_is_zero_when_empty_and_follows_content():
    store = mt.MissionStore()
    assert [store.opaque_id(t) for t in (MISSION, FENCE, RALLY)] == [0, 0, 0] and store.items(FENCE) == ()
    store.replace(MISSION, OLD)
    assert store.opaque_id(MISSION) == mt.opaque_id(list(OLD)) != mt.opaque_id(OLD[::-1]) != 0


def test_a_check_refuses_a_complete_upload_with_its_result_and_reason():
    """The vehicle's feasibility check (``check``) sees the whole valid list; a refusal is the ACK
    with its MAV_MISSION_RESULT and a STATUSTEXT, and the stored list stays."""
    link = Link()
    seen = []

    def check(mission_type, items):
        seen.append((mission_type, items))
        return (mt.INVALID_PARAM7, "Mission rejected: waypoint 2 below home") if items[1].z < 0 else None

    link.proto = mt.MissionProtocol(link.store, new_mavlink(*VEHICLE), check=check,
                                    on_change=lambda mtype, items: link.changes.append((mtype, items)))
    bad = (wp(0), wp(1, z=-100.0))
    replies = link.upload(bad)
    assert briefs(replies[-1]) == [("MISSION_ACK", mt.INVALID_PARAM7),
                                   ("STATUSTEXT", "Mission rejected: waypoint 2 below home")]
    assert [(mtype, keys(items)) for mtype, items in seen] == [(MISSION, keys(bad))] and link.old_intact()
    good = (wp(0), wp(1))
    assert briefs(link.upload(good)[-1]) == ack(mt.ACCEPTED) and keys(link.store.items(MISSION)) == keys(good)
