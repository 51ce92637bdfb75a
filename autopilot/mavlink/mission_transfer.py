"""The mission protocol (PX4's ``mavlink_mission.cpp``) for mission, fence and rally lists: upload,
download, clear and set current, with PX4's retries and timeouts. No sockets, no clock: time is
simulation seconds, passed in.

- :func:`validate` / :func:`validate_items`: MAV_MISSION_RESULT of one item / of a whole list.
- :class:`MissionStore`: the stored lists, each replaced only whole.
- :class:`MissionProtocol`: ``handle(msg, t, sender)`` and ``poll(t)`` return the messages to send,
  each with the (sysid, compid) of the peer it is for.

An upload is atomic: the store keeps the old list, intact, until the last item is in, the
whole list is valid and the vehicle finds it feasible (``check``; also when the upload fails,
times out or another GCS interferes).

On a lossy link (docs/gcs.md#lossy-links): the final MISSION_ACK is repeated in each of the next
``FINAL_ACK_REPEATS`` polls (MAVSDK never re-sends the last item, so a lost final ACK was a failed
upload; the copies go out at once, as a later one could reach the client's next transfer, which
takes any ACK as its own), a repeat of the last upload's final item gets its ACK again (clients
that re-send it on a timeout), and a stale item (seq below the one expected: a duplicate or a
late retransmission, also of the last upload) is ignored (the re-request timer covers a loss;
answering it would spend the client's retries or end its next transfer). Downloads
keep no state (MAVProxy's ``wp list`` ends without an ACK), so they never lock the store.
The pymavlink common dialect (2.4.50) has no ``opaque_id`` field in MISSION_COUNT/MISSION_ACK:
the id is kept in the store (for MISSION_CURRENT) but cannot go on the wire.
"""
from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import common as mavlink

from autopilot.navigator.mission_item import FENCE, MISSION, RALLY, MissionItemInt
from coax_link import wire

# --- MAV_MISSION_RESULT ------------------------------------------------------------------------
ACCEPTED = mavlink.MAV_MISSION_ACCEPTED  # 0
ERROR = mavlink.MAV_MISSION_ERROR  # 1
UNSUPPORTED_FRAME = mavlink.MAV_MISSION_UNSUPPORTED_FRAME  # 2
UNSUPPORTED = mavlink.MAV_MISSION_UNSUPPORTED  # 3
NO_SPACE = mavlink.MAV_MISSION_NO_SPACE  # 4
INVALID_PARAM1, INVALID_PARAM2 = mavlink.MAV_MISSION_INVALID_PARAM1, mavlink.MAV_MISSION_INVALID_PARAM2  # 6, 7
INVALID_PARAM5, INVALID_PARAM6 = mavlink.MAV_MISSION_INVALID_PARAM5_X, mavlink.MAV_MISSION_INVALID_PARAM6_Y  # 10, 11
INVALID_PARAM7 = mavlink.MAV_MISSION_INVALID_PARAM7  # 12
INVALID_SEQUENCE = mavlink.MAV_MISSION_INVALID_SEQUENCE  # 13

MISSION_TYPES = (MISSION, FENCE, RALLY)
MISSION_TYPE_ALL = mavlink.MAV_MISSION_TYPE_ALL  # 255: MISSION_CLEAR_ALL of every list

# --- MAV_FRAME, MAV_CMD --------------------------------------------------------------------------
FRAME_MISSION = mavlink.MAV_FRAME_MISSION  # 2: x/y/z are plain params 5-7
GLOBAL_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                           mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                           mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
DO_FRAMES = frozenset({FRAME_MISSION, mavlink.MAV_FRAME_GLOBAL})  # some GCSs send DO items in frame 0

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT  # 16
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME  # 19
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH  # 20
NAV_LAND, NAV_TAKEOFF = mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_TAKEOFF  # 21, 22
NAV_DELAY = mavlink.MAV_CMD_NAV_DELAY  # 93
DO_JUMP, DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_JUMP, mavlink.MAV_CMD_DO_CHANGE_SPEED  # 177, 178
FENCE_RETURN_POINT = mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT  # 5000
FENCE_POLYGON_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION  # 5001
FENCE_POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION  # 5002
FENCE_CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION  # 5003
FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION  # 5004
RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT  # 5100

# --- timing and identities ----------------------------------------------------------------------
RETRY_S = 0.5  # re-request the expected item after this long without it
TIMEOUT_S = 5.0  # abort an upload after this long without an item from the GCS
FINAL_ACK_REPEATS = 2  # the final MISSION_ACK of an upload is sent again this often (all 3 lost: 0.2**3 at 20 % loss)
COMP_ID_MISSIONPLANNER = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190: PX4 also takes it as a target
LAT_MAX_E7, LON_MAX_E7 = 900_000_000, 1_800_000_000  # degE7
INT32_MAX = wire.INT_RANGES["int32_t"][1]

Sender = tuple[int, int]  # (sysid, compid) of a peer
Outgoing = tuple[mavlink.MAVLink_message, Sender]
# the vehicle's feasibility check of a complete, valid upload (mission_type, items): None to
# accept it, else (MAV_MISSION_RESULT, the reason sent as STATUSTEXT)
Check = Callable[[int, tuple[MissionItemInt, ...]], tuple[int, str] | None]


# --- validation ----------------------------------------------------------------------------------
def _lat_lon(item: MissionItemInt) -> int:
    if abs(item.x) > LAT_MAX_E7:
        return INVALID_PARAM5
    return INVALID_PARAM6 if abs(item.y) > LON_MAX_E7 else ACCEPTED


def _altitude(item: MissionItemInt) -> int:
    return ACCEPTED if math.isfinite(item.z) else INVALID_PARAM7


def _duration(item: MissionItemInt) -> int:
    """param1 = hold / loiter / delay time, s."""
    return ACCEPTED if math.isfinite(item.param1) and item.param1 >= 0 else INVALID_PARAM1


def _acceptance_radius(item: MissionItemInt) -> int:
    """param2 = acceptance radius, m (0 = default)."""
    return ACCEPTED if math.isfinite(item.param2) and item.param2 >= 0 else INVALID_PARAM2


def _speed(item: MissionItemInt) -> int:
    """param2 = speed, m/s (-1 = no change)."""
    s = item.param2
    return ACCEPTED if s == -1 or (math.isfinite(s) and s > 0) else INVALID_PARAM2


def _whole_at_least(v: float, lo: int) -> bool:
    return math.isfinite(v) and float(v).is_integer() and v >= lo


def _jump(item: MissionItemInt) -> int:
    """param1 = target seq, param2 = repeat count (-1 = forever)."""
    if not _whole_at_least(item.param1, 0):
        return INVALID_PARAM1
    return ACCEPTED if _whole_at_least(item.param2, -1) else INVALID_PARAM2


def _vertex_count(item: MissionItemInt) -> int:
    return ACCEPTED if _whole_at_least(item.param1, 3) else INVALID_PARAM1


def _circle_radius(item: MissionItemInt) -> int:
    """param1 = radius, m."""
    return ACCEPTED if math.isfinite(item.param1) and item.param1 > 0 else INVALID_PARAM1


@dataclass(frozen=True)
class _Spec:
    frames: frozenset[int]
    checks: tuple[Callable[[MissionItemInt], int], ...] = ()


_POSITION = (_lat_lon, _altitude)
_SPECS: dict[tuple[int, int], _Spec] = {
    (MISSION, NAV_WAYPOINT): _Spec(GLOBAL_FRAMES, (*_POSITION, _duration, _acceptance_radius)),
    (MISSION, NAV_LOITER_TIME): _Spec(GLOBAL_FRAMES, (*_POSITION, _duration)),
    (MISSION, NAV_RETURN_TO_LAUNCH): _Spec(GLOBAL_FRAMES | {FRAME_MISSION}),
    (MISSION, NAV_LAND): _Spec(GLOBAL_FRAMES, _POSITION),
    (MISSION, NAV_TAKEOFF): _Spec(GLOBAL_FRAMES, _POSITION),
    (MISSION, NAV_DELAY): _Spec(GLOBAL_FRAMES | {FRAME_MISSION}, (_duration,)),
    (MISSION, DO_JUMP): _Spec(DO_FRAMES, (_jump,)),
    (MISSION, DO_CHANGE_SPEED): _Spec(DO_FRAMES, (_speed,)),
    (FENCE, FENCE_RETURN_POINT): _Spec(GLOBAL_FRAMES, _POSITION),
    (FENCE, FENCE_POLYGON_INCLUSION): _Spec(GLOBAL_FRAMES, (_vertex_count, _lat_lon)),
    (FENCE, FENCE_POLYGON_EXCLUSION): _Spec(GLOBAL_FRAMES, (_vertex_count, _lat_lon)),
    (FENCE, FENCE_CIRCLE_INCLUSION): _Spec(GLOBAL_FRAMES, (_circle_radius, _lat_lon)),
    (FENCE, FENCE_CIRCLE_EXCLUSION): _Spec(GLOBAL_FRAMES, (_circle_radius, _lat_lon)),
    (RALLY, RALLY_POINT): _Spec(GLOBAL_FRAMES, _POSITION),
}


def validate(item: MissionItemInt) -> int:
    """MAV_MISSION_RESULT of one item for its mission_type: UNSUPPORTED for a command this vehicle
    does not fly, UNSUPPORTED_FRAME for a frame it does not take, INVALID_PARAMn for a bad value
    (x = param5 lat degE7, y = param6 lon degE7, z = param7 altitude m), else ACCEPTED."""
    spec = _SPECS.get((item.mission_type, item.command))
    if spec is None:
        return UNSUPPORTED
    if item.frame not in spec.frames:
        return UNSUPPORTED_FRAME
    for check in spec.checks:
        result = check(item)
        if result != ACCEPTED:
            return result
    return ACCEPTED


def _polygons_complete(items: Sequence[MissionItemInt]) -> bool:
    """Every polygon is param1 consecutive vertices of one command, each with that param1."""
    i = 0
    while i < len(items):
        head = items[i]
        if head.command in (FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION):
            group = items[i:i + int(head.param1)]
            if len(group) < head.param1 or any((v.command, v.param1) != (head.command, head.param1) for v in group):
                return False
            i += len(group)
        else:
            i += 1
    return True


def validate_items(items: Sequence[MissionItemInt]) -> int:
    """MAV_MISSION_RESULT of a whole list (each item valid, then the cross-item checks: DO_JUMP
    targets inside the list, fence polygons complete); both failures give INVALID_PARAM1."""
    for item in items:
        result = validate(item)
        if result != ACCEPTED:
            return result
    if any(i.command == DO_JUMP and i.param1 >= len(items) for i in items if i.mission_type == MISSION):
        return INVALID_PARAM1
    return ACCEPTED if _polygons_complete(items) else INVALID_PARAM1


# --- the store -----------------------------------------------------------------------------------
_PACKED = struct.Struct("<HBH4d2qdBBB")


def opaque_id(items: Sequence[MissionItemInt]) -> int:
    """CRC32 of the items' packed fields; 0 for an empty list."""
    crc = 0
    for i in items:
        crc = zlib.crc32(_PACKED.pack(i.seq, i.frame, i.command, i.param1, i.param2, i.param3, i.param4, i.x, i.y,
                                      i.z, i.current, i.autocontinue, i.mission_type), crc)
    return crc


class MissionStore:
    """The stored mission, fence and rally lists (tuples of MissionItemInt, seq = index), each with its
    opaque id; a list is only ever replaced whole."""

    def __init__(self) -> None:
        self._items: dict[int, tuple[MissionItemInt, ...]] = {t: () for t in MISSION_TYPES}
        self._ids: dict[int, int] = {t: 0 for t in MISSION_TYPES}

    def items(self, mission_type: int) -> tuple[MissionItemInt, ...]:
        return self._items[mission_type]

    def opaque_id(self, mission_type: int) -> int:
        return self._ids[mission_type]

    def replace(self, mission_type: int, items: Sequence[MissionItemInt]) -> None:
        self._items[mission_type] = tuple(items)
        self._ids[mission_type] = opaque_id(items)


# --- item <-> message ----------------------------------------------------------------------------
def _xy_scale(frame: int) -> float:
    """MISSION_ITEM float x/y per MISSION_ITEM_INT unit: deg per degE7, 1 in the MISSION frame."""
    return 1.0 if frame == FRAME_MISSION else 1e7


def item_from_message(msg: mavlink.MAVLink_message) -> MissionItemInt:
    """The MissionItemInt of a MISSION_ITEM_INT, or of a legacy MISSION_ITEM (float lat/lon deg to degE7)."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        scale = _xy_scale(msg.frame)
        x, y = (wire.saturate(v * scale, "int32_t", unknown=INT32_MAX) for v in (x, y))  # NaN: an invalid latitude
    return MissionItemInt(msg.seq, msg.frame, msg.command, msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z,
                       msg.current, msg.autocontinue, msg.mission_type)


# --- the protocol --------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Upload:
    """An upload in progress: items received so far (seq 0 .. len-1)."""
    sender: Sender
    mission_type: int
    count: int
    items: tuple[MissionItemInt, ...]
    t_recv: float  # last message from the GCS that moved the upload (COUNT, item), s
    t_sent: float  # last MISSION_REQUEST_INT sent, s


@dataclass(frozen=True)
class _Finished:
    """The last upload that got to its final item: its ACK (``result``) goes out ``repeats`` more
    times, and a repeat of the final item gets it again."""
    sender: Sender
    mission_type: int
    count: int
    result: int
    repeats: int


class MissionProtocol:
    """PX4's mission protocol over one vehicle's store. ``mav``: a pymavlink MAVLink with the
    vehicle's srcSystem/srcComponent (only used to build messages). ``on_change(mission_type,
    items)`` runs after a list is replaced (upload accepted, count 0, clear); ``on_set_current(seq)``
    on a MISSION_SET_CURRENT in range while no upload runs (the vehicle answers with MISSION_CURRENT
    itself); ``check`` may refuse a complete upload (``Check``). While one GCS uploads, every
    transfer message of any other gets MISSION_ACK ERROR."""

    def __init__(self, store: MissionStore, mav: mavlink.MAVLink, max_items: int = 500,
                 on_change: Callable[[int, tuple[MissionItemInt, ...]], None] | None = None,
                 on_set_current: Callable[[int], bool] | None = None, check: Check | None = None):
        self.store = store
        self._mav = mav
        self.max_items = max_items
        self._on_change = on_change
        self._on_set_current = on_set_current
        self._check = check
        self._upload: _Upload | None = None
        self._finished: _Finished | None = None
        self._handlers = {
            "MISSION_COUNT": self._count, "MISSION_ITEM_INT": self._item, "MISSION_ITEM": self._item,
            "MISSION_REQUEST_LIST": self._request_list, "MISSION_REQUEST_INT": self._request,
            "MISSION_REQUEST": self._request, "MISSION_CLEAR_ALL": self._clear_all, "MISSION_ACK": self._ack,
            "MISSION_SET_CURRENT": self._set_current,
        }

    @property
    def uploading(self) -> bool:
        """An upload is in progress (the store still holds the old lists)."""
        return self._upload is not None

    def handle(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        """Replies to one received message (t: simulation time, s; sender: its (sysid, compid)).
        Messages of other ids, or for another system (not ours or 0) or component (not ours, 0 or
        190 as PX4), are dropped silently."""
        handler = self._handlers.get(msg.get_type())
        if handler is None or not self._for_us(msg):
            return []
        if handler == self._ack:  # never answered
            return self._ack(msg, t, sender)
        mission_type = getattr(msg, "mission_type", MISSION)
        if mission_type not in MISSION_TYPES and not (handler == self._clear_all and mission_type == MISSION_TYPE_ALL):
            return [self._ack_msg(sender, UNSUPPORTED, mission_type)]
        up = self._upload
        if up is not None and up.sender != sender and handler != self._set_current:
            return [self._ack_msg(sender, ERROR, mission_type)]  # busy with another GCS's upload
        return handler(msg, t, sender)

    def poll(self, t: float) -> list[Outgoing]:
        """Timers of an upload: re-request the expected item every RETRY_S, abort after TIMEOUT_S
        without progress (MISSION_ACK ERROR and STATUSTEXT "Operation timeout"); after it, repeat
        the final ACK."""
        up, done = self._upload, self._finished
        if up is None:
            if done is None or done.repeats == 0:
                return []
            self._finished = replace(done, repeats=done.repeats - 1)
            return [self._ack_msg(done.sender, done.result, done.mission_type)]
        if t - up.t_recv >= TIMEOUT_S:
            self._upload = None
            return [self._ack_msg(up.sender, ERROR, up.mission_type), self._text(up.sender, "Operation timeout")]
        if t - up.t_sent >= RETRY_S:
            return self._request_next(up, t)
        return []

    # --- helpers
    def _for_us(self, msg: mavlink.MAVLink_message) -> bool:
        return (msg.target_system in (self._mav.srcSystem, 0)
                and msg.target_component in (self._mav.srcComponent, 0, COMP_ID_MISSIONPLANNER))

    def _ack_msg(self, dest: Sender, result: int, mission_type: int) -> Outgoing:
        return self._mav.mission_ack_encode(dest[0], dest[1], result, mission_type), dest

    def _text(self, dest: Sender, text: str) -> Outgoing:
        return wire.encode_statustext(mavlink.MAV_SEVERITY_WARNING, text), dest

    def _request_next(self, up: _Upload, t: float) -> list[Outgoing]:
        self._upload = replace(up, t_sent=t)
        dest = up.sender
        return [(self._mav.mission_request_int_encode(dest[0], dest[1], len(up.items), up.mission_type), dest)]

    def _replace(self, mission_type: int, items: Sequence[MissionItemInt], dest: Sender) -> list[Outgoing]:
        self._finished = None
        self.store.replace(mission_type, items)
        if self._on_change is not None:
            self._on_change(mission_type, self.store.items(mission_type))
        return [self._ack_msg(dest, ACCEPTED, mission_type)]

    def _end(self, result: int, up: _Upload) -> list[Outgoing]:
        self._upload = None
        return [self._ack_msg(up.sender, result, up.mission_type)]

    # --- upload
    def _final_ack(self, up: _Upload, result: int) -> list[Outgoing]:
        """The ACK of an upload's last item, remembered to be repeated."""
        self._finished = _Finished(up.sender, up.mission_type, up.count, result, FINAL_ACK_REPEATS)
        return [self._ack_msg(up.sender, result, up.mission_type)]

    def _count(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        self._upload = self._finished = None  # a new COUNT from the uploading GCS restarts its upload
        if msg.count == 0:
            return self._replace(msg.mission_type, (), sender)
        if msg.count > self.max_items:
            return [self._ack_msg(sender, NO_SPACE, msg.mission_type)]
        return self._request_next(_Upload(sender, msg.mission_type, msg.count, (), t, t), t)

    def _item(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        up, done = self._upload, self._finished
        if up is None and done is not None and (done.sender, done.mission_type) == (sender, msg.mission_type) \
                and msg.seq < done.count:  # an item of the last upload again
            last = msg.seq == done.count - 1  # re-sent as its final ACK was lost
            return [self._ack_msg(sender, done.result, done.mission_type)] if last else []
        if up is None or msg.mission_type != up.mission_type:
            return [self._ack_msg(sender, ERROR, msg.mission_type)]  # no upload of this list
        seq = len(up.items)
        if msg.seq < seq:  # a duplicate or a late retransmission: already stored
            return []
        if msg.seq != seq:
            return self._end(INVALID_SEQUENCE, up)
        item = item_from_message(msg)
        result = validate(item)
        if result != ACCEPTED:
            return self._end(result, up)
        up = replace(up, items=up.items + (item,), t_recv=t)
        if len(up.items) < up.count:
            return self._request_next(up, t)
        self._upload = None
        result = validate_items(up.items)
        if result != ACCEPTED:
            return self._final_ack(up, result)
        refusal = self._check(up.mission_type, up.items) if self._check is not None else None
        if refusal is not None:
            result, why = refusal
            return [*self._final_ack(up, result), self._text(sender, why)]
        self._replace(up.mission_type, up.items, sender)
        return self._final_ack(up, ACCEPTED)

    def _ack(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        """A GCS's ACK ends a download (nothing to do) or cancels its own upload."""
        up = self._upload
        if up is not None and up.sender == sender and msg.mission_type == up.mission_type:
            self._upload = None
        return []

    # --- download
    def _request_list(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        n = len(self.store.items(msg.mission_type))
        return [(self._mav.mission_count_encode(sender[0], sender[1], n, msg.mission_type), sender)]

    def _request(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        items = self.store.items(msg.mission_type)
        if not 0 <= msg.seq < len(items):
            return [self._ack_msg(sender, INVALID_SEQUENCE, msg.mission_type)]
        i = items[msg.seq]
        x, y = i.x, i.y
        encode = self._mav.mission_item_int_encode
        if msg.get_type() == "MISSION_REQUEST":
            scale = _xy_scale(i.frame)
            x, y, encode = x / scale, y / scale, self._mav.mission_item_encode
        return [(encode(sender[0], sender[1], i.seq, i.frame, i.command, i.current, i.autocontinue, i.param1,
                        i.param2, i.param3, i.param4, x, y, i.z, i.mission_type), sender)]

    # --- clear, set current
    def _clear_all(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        """Clear one list, or all three for MAV_MISSION_TYPE_ALL (one ACK with that type)."""
        types = MISSION_TYPES if msg.mission_type == MISSION_TYPE_ALL else (msg.mission_type,)
        for mission_type in types:
            self._replace(mission_type, (), sender)
        return [self._ack_msg(sender, ACCEPTED, msg.mission_type)]

    def _set_current(self, msg: mavlink.MAVLink_message, t: float, sender: Sender) -> list[Outgoing]:
        if self._upload is not None:  # PX4: idle only
            return [self._text(sender, "Mission set current ignored: busy")]
        n = len(self.store.items(MISSION))
        if not 0 <= msg.seq < n:
            return [self._text(sender, f"Mission item {msg.seq} out of range (count {n})")]
        if self._on_set_current is not None:
            self._on_set_current(msg.seq)
        return []
