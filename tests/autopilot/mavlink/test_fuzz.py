"""Hostile input on the UDP links: >= 10^4 mutated, truncated, mis-addressed and garbage frames
go through a real UdpEndpoint into the MAVLink module. Nothing crashes, the stored mission and
the parameters are unchanged, and the vehicle still answers."""
import random
import socket

from pymavlink.dialects.v20 import common as mavlink

from autopilot.mavlink.link import GCS
from autopilot.mavlink.udp import UdpEndpoint
from coax_link import wire
from tests.autopilot.mavlink.linkloop import LinkLoop
from tests.autopilot.mavlink.test_link import upload, waypoint

M = mavlink
# messages whose valid, correctly addressed form legitimately changes stored state
STATE_CHANGING = {M.MAVLINK_MSG_ID_PARAM_SET, M.MAVLINK_MSG_ID_MISSION_COUNT, M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL,
                  M.MAVLINK_MSG_ID_MISSION_ITEM_INT, M.MAVLINK_MSG_ID_MISSION_ITEM, M.MAVLINK_MSG_ID_COMMAND_LONG,
                  M.MAVLINK_MSG_ID_COMMAND_INT, M.MAVLINK_MSG_ID_SET_MODE, M.MAVLINK_MSG_ID_MISSION_SET_CURRENT,
                  M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED}


def seed_frames(gcs):
    """Valid frames of the kinds a GCS sends, addressed to vehicle 1."""
    return [gcs.param_set_encode(1, 1, b"MPC_XY_CRUISE", 1.0, M.MAV_PARAM_TYPE_REAL32),
            gcs.mission_count_encode(1, 1, 3, 0), gcs.mission_clear_all_encode(1, 1, 0),
            gcs.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
            gcs.set_mode_encode(1, 1, 50593792), gcs.param_request_list_encode(1, 1),
            gcs.mission_request_list_encode(1, 1, 0), gcs.heartbeat_encode(6, 8, 0, 0, 0, 3),
            gcs.mission_item_int_encode(1, 1, 0, 3, 16, 1, 1, 0, 0, 0, 0, 1, 2, 3.0, 0)]


def mutate(rng, data: bytes) -> bytes:
    b = bytearray(data)
    kind = rng.randrange(4)
    if kind == 0:  # change bytes (the CRC no longer matches)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] ^= rng.randrange(1, 256)
    elif kind == 1:  # truncated
        b = b[:rng.randrange(1, len(b))]
    elif kind == 2:  # garbage
        b = bytearray(rng.randbytes(rng.randint(1, 280)))
    else:  # a frame cut short, noise, then a frame with its last byte changed
        tail = bytearray(b)
        tail[-1] ^= rng.randrange(1, 256)
        b = b[:rng.randrange(1, len(b))] + bytearray(rng.randbytes(rng.randint(0, 8))) + tail
    return bytes(b)


def mis_addressed(rng, gcs):
    """Valid CRC, random payload: any message id, but state-changing ones aimed at another system."""
    msg_id = rng.choice(sorted(M.mavlink_map))
    cls = M.mavlink_map[msg_id]
    body = bytearray(rng.randbytes(cls.unpacker.size))
    names = cls.ordered_fieldnames
    if "target_system" in names or msg_id in STATE_CHANGING:
        if msg_id in STATE_CHANGING and "target_system" not in names:
            return None
        off = sum(struct_size(cls, f) for f in names[:names.index("target_system")])
        body[off] = rng.choice([2, 3, 77, 250])  # not us
    try:
        msg = gcs.decode(_frame(gcs, cls, bytes(body)))
    except Exception:  # noqa: BLE001 - a payload pymavlink itself refuses to build
        return None
    return msg.pack(gcs) if msg is not None else None


def struct_size(cls, field):
    import struct
    i = cls.ordered_fieldnames.index(field)
    fmt = cls.native_format.decode() if isinstance(cls.native_format, (bytes, bytearray)) else cls.native_format
    return struct.calcsize("<" + fmt[1:][i]) * cls.array_lengths[i] if cls.array_lengths[i] else \
        struct.calcsize("<" + fmt[1:][i])


def _frame(gcs, cls, payload: bytes) -> bytes:
    """A MAVLink 2 frame with a valid CRC around a raw payload."""
    from pymavlink.generator.mavcrc import x25crc
    hdr = bytes([0xFD, len(payload), 0, 0, gcs.seq & 255, gcs.srcSystem, gcs.srcComponent,
                 cls.id & 255, (cls.id >> 8) & 255, cls.id >> 16])
    crc = x25crc(hdr[1:] + payload)
    crc.accumulate(bytes([cls.crc_extra]))
    return hdr + payload + bytes([crc.crc & 255, crc.crc >> 8])


def test_fuzz_leaves_mission_and_params_intact_and_the_vehicle_answering():
    loop = LinkLoop()
    items = [waypoint(loop, i, 2.0 * i, 0.0, 2.0) for i in range(3)]
    assert upload(loop, items).type == M.MAV_MISSION_ACCEPTED
    mission_before = loop.module.missions.items(0)
    hash_before = loop.params.hash()
    ep = UdpEndpoint(1, 1, ("127.0.0.1", 0), ("127.0.0.1", 9))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target = ep.sock.getsockname()
    rng = random.Random(1234)
    gcs = wire.new_mavlink(245, 190)
    seeds = [m.pack(gcs) for m in seed_frames(gcs)]
    sent = handled = 0
    try:
        while sent < 12000:
            data = mutate(rng, rng.choice(seeds)) if rng.random() < 0.7 else mis_addressed(rng, gcs)
            if not data:
                continue
            tx.sendto(data, target)
            sent += 1
            if sent % 50 == 0:
                for msg in ep.receive():
                    loop.module.handle(GCS, msg, loop.t)
                    handled += 1
                loop.module.drain()
        for msg in ep.receive():
            loop.module.handle(GCS, msg, loop.t)
            handled += 1
    finally:
        tx.close()
        ep.close()
    loop.module.drain()
    assert sent >= 10_000 and ep.bad > 1000 and handled > 1000  # both paths were exercised
    assert loop.module.missions.items(0) == mission_before
    assert loop.params.hash() == hash_before and not loop.vehicle.armed
    loop.run(1.0)
    t0 = loop.t
    loop.send(loop.gcs.param_request_read_encode(1, 1, b"MPC_XY_CRUISE", -1))
    assert [m for m in loop.take("PARAM_VALUE", t0 - 1e-9) if m.param_id == "MPC_XY_CRUISE"]
    loop.send(loop.gcs.mission_request_list_encode(1, 1, 0))
    assert loop.take("MISSION_COUNT", t0 - 1e-9)[-1].count == 3
