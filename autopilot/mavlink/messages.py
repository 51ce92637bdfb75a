"""Message-level facts of the vehicle's MAVLink identity: ids, capabilities, versions, and
PROTOCOL_VERSION (#300), which pymavlink 2.4.50's dialects lack (docs/px4-reference.md#autopilot-capabilities).

Importing this module registers PROTOCOL_VERSION with the v20 ``common`` dialect, so parsers
built after that (ours and test peers') decode it.
"""
from __future__ import annotations

import struct
from collections.abc import Iterable
from types import ModuleType

from pymavlink.dialects.v20 import common as mavlink

MAV_TYPE_COAXIAL = mavlink.MAV_TYPE_COAXIAL  # 3
MAV_AUTOPILOT_PX4 = mavlink.MAV_AUTOPILOT_PX4  # 12
GCS_BASE_PORT, API_BASE_PORT = 14550, 14540  # where the links send (+ instance for the API link)
GCS_LOCAL_BASE_PORT, API_LOCAL_BASE_PORT = 18570, 14580  # where they are bound (+ instance)

# AUTOPILOT_VERSION: PX4's capability set (docs/px4-reference.md#autopilot-capabilities), without FTP (we have none)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
FLIGHT_SW_VERSION = (1, 15, 0, mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL)  # major, minor, patch, type: >= 1.4.1 for QGC
MSG_ID_PROTOCOL_VERSION = 300  # PROTOCOL_VERSION's message id (no MAVLINK_MSG_ID_ in pymavlink 2.4.50)


def sw_version(major: int, minor: int, patch: int, kind: int) -> int:
    """flight_sw_version as PX4 packs it (QGC and MAVSDK decode it)."""
    return major << 24 | minor << 16 | patch << 8 | kind


class MAVLink_protocol_version_message(mavlink.MAVLink_message):
    """PROTOCOL_VERSION (#300): MAVLink versions this vehicle speaks (x100)."""

    id = MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    fielddisplays_by_name: dict = {}
    fieldenums_by_name: dict = {}
    fieldunits_by_name: dict = {}
    native_format = bytearray(b"<HHHBB")
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, 8, 8]
    array_lengths = [0, 0, 0, 8, 8]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int, spec_version_hash: Iterable[int],
                 library_version_hash: Iterable[int]):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field, self._instance_offset = None, -1
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash = list(spec_version_hash)
        self.library_version_hash = list(library_version_hash)

    def pack(self, mav: mavlink.MAVLink, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self.unpacker.pack(
            self.version, self.min_version, self.max_version, *self.spec_version_hash, *self.library_version_hash),
            force_mavlink1=force_mavlink1)


def register(dialect: ModuleType) -> None:
    """Teach a pymavlink dialect module's parser PROTOCOL_VERSION (ours is registered at import)."""
    dialect.mavlink_map.setdefault(MSG_ID_PROTOCOL_VERSION, MAVLink_protocol_version_message)


register(mavlink)


def protocol_version() -> MAVLink_protocol_version_message:
    """What PX4 answers: version 200, min 100, max 200 (we speak MAVLink 2 of the common set)."""
    return MAVLink_protocol_version_message(200, 100, 200, bytes(8), bytes(8))
