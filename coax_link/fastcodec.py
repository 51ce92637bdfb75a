"""Fixed-layout MAVLink 2 framing of the simulator link's per-step messages (HIL_SENSOR,
HIL_GPS, HIL_STATE_QUATERNION, DEBUG_VECT, BATTERY_STATUS, HIL_ACTUATOR_CONTROLS): one ``struct`` call and one
CRC per frame instead of pymavlink's generic parser and message objects.

pymavlink stays the reference: layouts, CRC extras and field order come from its generated
message classes, frames are byte-identical to ``MAVLink_message.pack`` (unsigned, trailing zero
bytes of the payload stripped), and anything else (other message ids, MAVLink 1, signed frames,
bad CRCs, garbage, a frame split across reads) goes to pymavlink's own parser
(tests/coax_link/test_fastcodec.py proves both).

Decoded messages are ``FastMessage`` tuples with the pymavlink message's field names (declared
order; arrays as lists, char arrays as str) and its ``get_msgId`` / ``get_type`` /
``get_srcSystem`` / ``get_srcComponent``.
"""
from __future__ import annotations

import struct
from collections import namedtuple
from operator import itemgetter
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import common as mavlink

STX_V2 = 253
HEADER_LEN = 10  # STX .. msgid[3]
FRAME_OVERHEAD = HEADER_LEN + 2  # + CRC
_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")

if mavlink.mcrf4xx is not None:  # fastcrc: pymavlink's x25crc without its wrapper object
    def _crc(buf: bytes) -> int:
        return mavlink.mcrf4xx(buf, 0xFFFF)
else:
    def _crc(buf: bytes) -> int:
        return mavlink.x25crc(buf).crc


class FastMessage(tuple):
    """Base of the decoded messages: a tuple of the fields, then the sender's ids."""
    __slots__ = ()
    msg_id = -1
    msgname = ""

    def get_msgId(self) -> int:
        return self.msg_id

    def get_type(self) -> str:
        return self.msgname

    def get_srcSystem(self) -> int:
        return self[-2]

    def get_srcComponent(self) -> int:
        return self[-1]

    if TYPE_CHECKING:
        def __getattr__(self, name: str) -> Any:
            """The fields: those of the pymavlink message (each subclass is a namedtuple of them)."""


class Layout:
    """One message's wire layout, from its pymavlink class."""

    def __init__(self, cls: type[mavlink.MAVLink_message]):
        self.msg_id, self.crc_extra = cls.id, bytes((cls.crc_extra,))
        self.struct, self.size = cls.unpacker, cls.unpacker.size
        n = len(cls.fieldnames)
        wire_len = [cls.lengths[cls.orders[i]] for i in range(n)]  # per declared field
        start = [sum(cls.lengths[:cls.orders[i]]) for i in range(n)]  # its first item in the unpacked tuple
        chars = [cls.fieldtypes[i] == "char" for i in range(n)]
        self._simple = all(L == 1 for L in wire_len) and not any(chars)
        # declared -> wire (pack) and wire -> declared (unpack) for messages without arrays or strings
        self._to_wire = itemgetter(*(cls.fieldnames.index(f) for f in cls.ordered_fieldnames))
        self._from_wire = itemgetter(*start)
        self._plan = [(cls.fieldnames.index(f), cls.lengths[j]) for j, f in enumerate(cls.ordered_fieldnames)]
        self._fields = list(zip(start, wire_len, chars, strict=True))
        # one class per pymavlink message class, named after it (mypy wants a literal name)
        base = namedtuple(cls.msgname.lower(), [*cls.fieldnames, "src_system", "src_component"])  # type: ignore[misc]
        self.type = type(cls.__name__.replace("MAVLink_", "Fast_"), (FastMessage, base),
                         {"__slots__": (), "msg_id": cls.id, "msgname": cls.msgname})

    def payload(self, fields: tuple) -> bytes:
        """The packed payload (full length) of fields in pymavlink's constructor order (char
        arrays as bytes)."""
        if self._simple:
            return self.struct.pack(*self._to_wire(fields))
        flat: list[Any] = []
        for i, L in self._plan:
            if L == 1:
                flat.append(fields[i])
            else:
                flat.extend(fields[i])
        return self.struct.pack(*flat)

    def decode(self, payload: bytes, src_system: int, src_component: int) -> FastMessage:
        """The message of a (possibly zero-truncated) payload, as pymavlink decodes it."""
        if len(payload) < self.size:
            payload += bytes(self.size - len(payload))
        t = self.struct.unpack(payload)
        if self._simple:
            return tuple.__new__(self.type, (*self._from_wire(t), src_system, src_component))
        out: list[Any] = []
        for s, L, char in self._fields:
            v = t[s]
            if char:  # pymavlink: strip trailing NULs, then cut at the first NUL, ascii
                v = v.rstrip(b"\x00").split(b"\x00", 1)[0].decode("ascii", errors="replace")
            elif L > 1:
                v = list(t[s:s + L])
            out.append(v)
        return tuple.__new__(self.type, (*out, src_system, src_component))


LAYOUTS: dict[int, Layout] = {cls.id: Layout(cls) for cls in (
    mavlink.MAVLink_hil_sensor_message, mavlink.MAVLink_hil_gps_message,
    mavlink.MAVLink_hil_state_quaternion_message, mavlink.MAVLink_debug_vect_message,
    mavlink.MAVLink_battery_status_message, mavlink.MAVLink_hil_actuator_controls_message)}


def pack(mav: mavlink.MAVLink, msg_id: int, fields: tuple) -> bytes:
    """The MAVLink 2 frame of message ``msg_id`` (one of LAYOUTS) with fields in pymavlink's
    constructor order, from ``mav``'s ids and sequence number (advanced, as ``wire.pack``).
    Byte-identical to ``wire.pack(mav, MAVLink_<msg>_message(*fields))``; unsigned only."""
    if mav.signing.sign_outgoing:
        raise ValueError("fastcodec.pack does not sign: use wire.pack")
    lay = LAYOUTS[msg_id]
    payload = lay.payload(fields).rstrip(b"\x00") or b"\x00"  # MAVLink 2: >= 1 payload byte
    frame = _HEADER.pack(STX_V2, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                         msg_id & 0xFFFF, msg_id >> 16) + payload
    mav.seq = (mav.seq + 1) & 255
    return frame + _CRC.pack(_crc(frame[1:] + lay.crc_extra))


class FastMAVLink(mavlink.MAVLink):
    """pymavlink's MAVLink with a ``parse_buffer`` that decodes the LAYOUTS messages itself.

    Whole unsigned MAVLink 2 frames of those ids with a good CRC become FastMessages; from the
    first byte that is anything else, the rest of the buffer goes to pymavlink's parser (which
    also keeps a frame split across buffers: until its buffer is empty again, every buffer goes
    to it). Fast-decoded frames skip pymavlink's per-link counters (packets received, loss).
    Returns a list (pymavlink: None when empty)."""

    def parse_buffer(self, buf: bytes) -> list[mavlink.MAVLink_message | FastMessage]:
        if self.buf_len() or self.signing.secret_key is not None:
            return super().parse_buffer(buf) or []
        out: list[mavlink.MAVLink_message | FastMessage] = []
        pos, n = 0, len(buf)
        layouts = LAYOUTS
        while pos < n:
            if n - pos >= FRAME_OVERHEAD and buf[pos] == STX_V2 and buf[pos + 2] == 0:
                mlen = buf[pos + 1]
                end = pos + FRAME_OVERHEAD + mlen
                lay = layouts.get(buf[pos + 7] | buf[pos + 8] << 8 | buf[pos + 9] << 16)
                if (lay is not None and end <= n and mlen <= lay.size
                        and _crc(buf[pos + 1:end - 2] + lay.crc_extra) == buf[end - 2] | buf[end - 1] << 8):
                    out.append(lay.decode(buf[pos + HEADER_LEN:end - 2], buf[pos + 5], buf[pos + 6]))
                    pos = end
                    continue
            out.extend(super().parse_buffer(buf[pos:]) or ())
            break
        return out
