"""fastcodec against pymavlink: byte-identical frames, identical decoded fields, and pymavlink's
own parser for everything else (other ids, garbage, bad CRCs, MAVLink 1, frames split across
buffers)."""
import struct

import numpy as np

from coax_link import fastcodec, wire
from coax_model.airframe import load_airframe
from coax_model.frames import Home
from sitl.core import SimulatorCore

mavlink = wire.mavlink
AF = load_airframe()
SCALING = wire.ActuatorScaling.from_airframe(AF)
_RANGES = {"uint8_t": (0, 255), "uint16_t": (0, 65535), "uint32_t": (0, 2**32 - 1), "uint64_t": (0, 2**64 - 1),
           "int8_t": (-128, 127), "int16_t": (-32768, 32767), "int32_t": (-2**31, 2**31 - 1)}


def random_fields(cls, rng) -> tuple:
    """Constructor fields of cls: random values, about a third of them zero (payloads get
    truncated), float32-exact floats incl. inf and NaN."""
    out = []
    for name, typ in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)] or 1

        def one(typ=typ):
            if rng.random() < 0.3:
                return 0.0 if typ == "float" else 0
            if typ == "float":
                x = rng.choice([rng.normal(0, 100), np.inf, -np.inf, np.nan], p=[.9, .03, .03, .04])
                return float(np.float32(x))
            lo, hi = _RANGES[typ]
            return int(rng.integers(lo, hi, endpoint=True, dtype=np.uint64 if typ == "uint64_t" else np.int64))
        if typ == "char":
            out.append(bytes(rng.integers(65, 91, int(rng.integers(0, n + 1))).astype(np.uint8)))
        else:
            out.append([one() for _ in range(n)] if n > 1 else one())
    return tuple(out)


def same(a, b) -> bool:
    """Values equal, floats bit for bit (NaN included)."""
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return isinstance(b, float) and struct.pack("<d", a) == struct.pack("<d", b)
    return a == b and type(a) is type(b)


def same_message(fast, ref) -> bool:
    return (isinstance(fast, fastcodec.FastMessage) and fast.get_msgId() == ref.get_msgId()
            and fast.get_type() == ref.get_type() and fast.get_srcSystem() == ref.get_srcSystem()
            and fast.get_srcComponent() == ref.get_srcComponent()
            and all(same(getattr(fast, f), getattr(ref, f)) for f in ref.fieldnames))


def test_frames_byte_identical_and_decoded_identically():
    rng = np.random.default_rng(1)
    ref_tx, fast_tx = mavlink.MAVLink(None, 7, 42), mavlink.MAVLink(None, 7, 42)
    rx, fast_rx = wire.new_mavlink(0, 0), wire.new_mavlink(0, 0, fast=True)
    for k in range(2000):
        lay = list(fastcodec.LAYOUTS.values())[k % len(fastcodec.LAYOUTS)]
        cls = mavlink.mavlink_map[lay.msg_id]
        fields = random_fields(cls, rng)
        frame = fastcodec.pack(fast_tx, lay.msg_id, fields)
        assert frame == wire.pack(ref_tx, cls(*fields)) and fast_tx.seq == ref_tx.seq
        (ref,) = rx.parse_buffer(frame)
        (fast,) = fast_rx.parse_buffer(frame)
        assert same_message(fast, ref), (fast, ref)


def _stream(rng) -> list[bytes]:
    """Step frames mixed with other messages, MAVLink 1, a bad CRC and garbage (the parts)."""
    tx, tx1 = wire.new_mavlink(1, 200), mavlink.MAVLink(None, 3, 4)
    core = SimulatorCore(AF, seed=3)
    parts = []
    for k in range(40):
        samples, truth = core.sensor_step()
        parts.append(wire.step_frames(tx, samples, truth if k % 3 == 0 else None, core.home))
        core.apply(np.zeros(4), False)
        core.advance()
        r = k % 8
        if r == 1:
            parts.append(wire.pack(tx, wire.encode_heartbeat_simulator()))
        elif r == 2:
            parts.append(wire.pack(tx, wire.encode_command_ack(511, 0, 1, 1)))
        elif r == 3:
            parts.append(bytes(rng.integers(0, 256, int(rng.integers(1, 30))).astype(np.uint8)))
        elif r == 4:
            bad = bytearray(wire.actuator_controls_frame(tx, 4000, [0.1, 0.2, 300.0, 310.0], SCALING, True))
            bad[-1] ^= 0x5A
            parts.append(bytes(bad))
        elif r == 5:
            v1 = mavlink.MAVLink_debug_vect_message(b"SERVO_ENC", 5, 1.0, 2.0, 0.0)
            parts.append(v1.pack(tx1, force_mavlink1=True))
    return parts


def _parse_all(mav, chunks) -> list:
    return [m for c in chunks for m in (mav.parse_buffer(c) or [])]


def test_other_frames_go_to_pymavlink_and_results_match():
    rng = np.random.default_rng(2)
    parts = _stream(rng)
    data = b"".join(parts)
    # the first frame split (pymavlink), the rest of step 0, step 1 whole (fast again: pymavlink's
    # buffer drained), then random cuts
    end0, end1 = np.cumsum([len(p) for p in parts[:2]]).tolist()
    cuts = [0, 11, end0, end1, *sorted(rng.choice(np.arange(end1 + 1, len(data)), 120, replace=False).tolist()),
            len(data)]
    for chunks in ([data], [data[a:b] for a, b in zip(cuts, cuts[1:], strict=False)]):
        ref = _parse_all(wire.new_mavlink(0, 0), chunks)
        fast = _parse_all(wire.new_mavlink(0, 0, fast=True), chunks)
        assert len(fast) == len(ref) > 100
        n_fast = 0
        for f, r in zip(fast, ref, strict=True):
            if isinstance(f, fastcodec.FastMessage):
                assert same_message(f, r)
                n_fast += 1
            else:  # pymavlink's own objects, bad data included
                assert type(f) is type(r) and f.get_msgId() == r.get_msgId()
                assert (f.to_dict() == r.to_dict()) if r.get_msgId() >= 0 else bytes(f.data) == bytes(r.data)
        assert n_fast >= 2  # up to the first foreign byte; after a split frame, once pymavlink's buffer drains


def test_step_and_actuator_frames_equal_packed_messages():
    core = SimulatorCore(AF, seed=4)
    home = Home()
    tx_ref, tx_fast = wire.new_mavlink(1, 200), wire.new_mavlink(1, 200)
    rng = np.random.default_rng(3)
    for k in range(300):
        samples, truth = core.sensor_step()
        msgs = [wire.encode_ground_truth(truth, home)] + wire.encode_step(samples)
        assert wire.step_frames(tx_fast, samples, truth, home) == b"".join(wire.pack(tx_ref, m) for m in msgs)
        assert wire.step_frames(tx_fast, samples) == b"".join(wire.pack(tx_ref, m) for m in msgs[1:])
        cmd = rng.uniform([-0.8, -0.8, -20, -20], [0.8, 0.8, 400, 400])
        armed = bool(k % 5)
        assert (wire.actuator_controls_frame(tx_fast, k * 4000, cmd, SCALING, armed)
                == wire.pack(tx_ref, wire.encode_actuator_controls(k * 4000, cmd, SCALING, armed)))
        core.apply(cmd, armed)
        core.advance()


def test_step_assembler_and_decoders_accept_fast_messages():
    core = SimulatorCore(AF, seed=5)
    tx = wire.new_mavlink(1, 200)
    rx, fast_rx = wire.new_mavlink(0, 0), wire.new_mavlink(0, 0, fast=True)
    a_ref, a_fast = wire.StepAssembler(), wire.StepAssembler()
    for k in range(200):
        samples, truth = core.sensor_step()
        data = wire.step_frames(tx, samples, truth, core.home)
        ref, fast = rx.parse_buffer(data), fast_rx.parse_buffer(data)
        gt_ref, gt_fast = wire.decode_ground_truth(ref[0]), wire.decode_ground_truth(fast[0])
        assert all(np.asarray(getattr(gt_ref, f)).tobytes() == np.asarray(getattr(gt_fast, f)).tobytes()
                   for f in gt_ref.__dataclass_fields__)
        s_ref, s_fast = [a_ref.feed(m) for m in ref][-1], [a_fast.feed(m) for m in fast][-1]
        assert repr(s_ref) == repr(s_fast) and a_ref.time_usec == a_fast.time_usec == k * 4000
        reply = wire.actuator_controls_frame(tx, k * 4000, [0.1, -0.1, 300.0, 290.0], SCALING, True)
        c_ref = wire.decode_actuator_controls(rx.parse_buffer(reply)[0], SCALING)
        c_fast = wire.decode_actuator_controls(fast_rx.parse_buffer(reply)[0], SCALING)
        assert c_ref.cmd.tobytes() == c_fast.cmd.tobytes() and c_ref.armed == c_fast.armed
        core.apply(np.zeros(4), False)
        core.advance()
