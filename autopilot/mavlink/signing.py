"""MAVLink 2 message signing on the vehicle's links (the MAVLink spec's signing; PX4's MAV_SIGN_CFG).

``Signing`` is the vehicle's: the 32-byte secret key, whether MAV_SIGN_CFG asks for signing, the
stream table of every link, the drop counters and where the key persists. ``LinkSigning`` is
one link's: it checks the frames heard (``admit``) and signs the frames sent (``pack``).
Signing is *active* when MAV_SIGN_CFG = 1 and a key is set; then

- every frame sent is signed (link id = the link's id, timestamp +1 per frame);
- a frame heard is kept if its signature is right and its timestamp newer than the last one of
  its stream (link id, sysid, compid), or, for a stream not heard yet, at most one minute older
  than ours; else it is dropped and counted ("bad" or "replayed");
- an unsigned frame is dropped and counted ("unsigned"), except RADIO_STATUS (the spec's
  allowed unsigned set) and HEARTBEAT, which the MAVLink module only uses to see that a ground
  station is there (``MavlinkModule.handle``; ``trusted`` is False for both).

pymavlink's ``MAVLink.check_signature`` does the SHA-256 and timestamp rules; it records a
stream's timestamp before it compares the signature, so a forged frame would move the stream
ahead and lock its owner out: ``LinkSigning`` puts the old value back when the check fails.

Timestamps are the spec's: 10 µs units since 1 January 2015 GMT; a key starts at the later
of the wall clock and the stored timestamp, and the timestamp persists with the key (at most a
minute old, and at ``save``), so it never goes back after a restart. The key file (JSON, mode
0600, written atomically) lives beside the parameter file: ``key_path``.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import astuple, dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

M = mavlink
KEY_BYTES = 32
EPOCH_2015_S = 1_420_070_400  # 1 January 2015 GMT in Unix seconds: the spec's timestamp origin
TICKS_PER_S = 100_000  # timestamp unit: 10 µs
NEW_STREAM_TICKS = 60 * TICKS_PER_S  # a new stream may be this much older than our timestamp (pymavlink's rule)
UNSIGNED_ALLOWED = frozenset({M.MAVLINK_MSG_ID_RADIO_STATUS, M.MAVLINK_MSG_ID_HEARTBEAT})
REPORT_PERIOD_S = 10.0  # sim time between STATUSTEXTs on drops
SAVE_PERIOD_S = 60.0  # wall time between timestamp saves (the spec: at least once a minute)
Stream = tuple[int, int, int]  # (link id, sysid, compid), as pymavlink keys its stream table


def wall_timestamp(now_s: float | None = None) -> int:
    """The spec's timestamp of Unix time now_s (s; default: now)."""
    return int(((time.time() if now_s is None else now_s) - EPOCH_2015_S) * TICKS_PER_S)


def parse_key(text: str) -> bytes:
    """The 32-byte key of 64 hex characters (whitespace around allowed); ValueError otherwise."""
    text = text.strip()
    if len(text) != 2 * KEY_BYTES:
        raise ValueError(f"a signing key is {2 * KEY_BYTES} hex characters, got {len(text)}")
    try:
        return bytes.fromhex(text)
    except ValueError:
        raise ValueError("a signing key is hex characters (0-9, a-f) only") from None


def key_path(params_path: Path) -> Path:
    """Where the key of the instance whose parameters are at ``params_path`` persists."""
    return params_path.with_name(f"{params_path.stem}-signing.json")


@dataclass
class Drops:
    """Frames dropped on a link."""
    unsigned: int = 0
    bad: int = 0  # wrong signature (wrong key or altered frame)
    replayed: int = 0  # timestamp not newer than its stream's last

    def __add__(self, other: Drops) -> Drops:
        return Drops(*(a + b for a, b in zip(astuple(self), astuple(other), strict=True)))

    def __sub__(self, other: Drops) -> Drops:
        return Drops(*(a - b for a, b in zip(astuple(self), astuple(other), strict=True)))


class LinkSigning:
    """One link's signing: ``admit`` on the frames heard, ``pack`` for the frames sent."""

    def __init__(self, owner: Signing, link_id: int):
        self.owner = owner
        self.mav = mavlink.MAVLink(None)  # its .signing checks and signs; the link's parser stays keyless
        self.mav.signing.link_id = link_id
        self.mav.signing.sign_outgoing = True
        self.mav.signing.stream_timestamps = owner.streams  # one table: a frame replayed on another link is stale too
        self.drops = Drops()

    def admit(self, msgs: Iterable[mavlink.MAVLink_message]) -> list[mavlink.MAVLink_message]:
        """The frames to hand on (all of them while signing is inactive); the rest counted."""
        if not self.owner.active:
            return list(msgs)
        out = []
        for m in msgs:
            if m.get_header().incompat_flags & M.MAVLINK_IFLAG_SIGNED:
                why = self._check(m)
                if why is None:
                    out.append(m)
                else:
                    self.count(why)
            elif m.get_msgId() in UNSIGNED_ALLOWED:
                out.append(m)
            else:
                self.count("unsigned")
        return out

    def count(self, why: str) -> None:
        """One frame dropped: why is a ``Drops`` field."""
        setattr(self.drops, why, getattr(self.drops, why) + 1)
        self.owner.dropped = True

    def _check(self, m: mavlink.MAVLink_message) -> str | None:
        """None if m's signature holds (m marked signed), else "bad" or "replayed"."""
        buf = bytearray(m.get_msgbuf())
        stream: Stream = (buf[-13], m.get_srcSystem(), m.get_srcComponent())
        last = self.owner.streams.get(stream)
        if self.mav.check_signature(buf, *stream[1:]):
            m._signed, m._link_id = True, stream[0]  # as pymavlink's decode marks a checked frame
            return None
        if last is None:  # pymavlink recorded the failed frame's timestamp: undo it
            self.owner.streams.pop(stream, None)
        else:
            self.owner.streams[stream] = last
        stamp = int.from_bytes(buf[-12:-6], "little")
        stale = stamp <= last if last is not None else stamp + NEW_STREAM_TICKS < self.mav.signing.timestamp
        return "replayed" if stale else "bad"

    def trusted(self, msg: mavlink.MAVLink_message) -> bool:
        """Whether msg (one ``admit`` handed on) may act: ``Signing.trusted``."""
        return self.owner.trusted(msg)

    def pack(self, msg: mavlink.MAVLink_message, mav: mavlink.MAVLink) -> bytes:
        """msg's bytes as ``mav`` (the link's identity and sequence) sends them; signed while active."""
        if not self.owner.active:
            return msg.pack(mav)
        self.mav.srcSystem, self.mav.srcComponent, self.mav.seq = mav.srcSystem, mav.srcComponent, mav.seq
        return msg.pack(self.mav)

    def _set_key(self, key: bytes | None, timestamp: int) -> None:
        self.mav.signing.secret_key = key
        self.mav.signing.timestamp = timestamp


class Signing:
    """The vehicle's signing state for ``links`` (link ids). ``enabled``: MAV_SIGN_CFG = 1;
    ``path``: the key file (None: the key lives only in memory). A key file that cannot be
    read raises ValueError (as a broken parameter file does)."""

    def __init__(self, enabled: bool, links: Iterable[int], path: Path | None = None):
        self.enabled, self.path = enabled, path
        self.streams: dict[Stream, int] = {}
        self.links = {link: LinkSigning(self, link) for link in links}
        self.key: bytes | None = None
        self._reported = Drops()  # the totals at the last report
        self._unreported = False  # frames dropped since the last report
        self._next_report = -float("inf")  # sim time, s
        self._no_key_said = False
        self._saved_at = time.monotonic()
        self.dropped = False  # a frame was dropped since the last ``poll``
        self.on_drops: Callable[[float, list[Drops]], None] | None = None  # (sim t, each link's drops): the ULog
        stored = self._load() if path is not None else None
        if stored is not None:
            self._use(*stored)

    @property
    def active(self) -> bool:
        return self.enabled and self.key is not None

    def trusted(self, msg: mavlink.MAVLink_message) -> bool:
        """Whether msg may act on the vehicle: always while signing is inactive, else if signed."""
        return not self.active or msg.get_signed()

    def timestamp(self) -> int:
        """Our current timestamp: the latest of the links'."""
        return max(ls.mav.signing.timestamp for ls in self.links.values())

    def set_key(self, key: bytes, initial_timestamp: int = 0) -> str:
        """A new key (an all-zero key with timestamp 0 removes it: the spec's way to stop
        signing), stored; returns what to tell the ground station."""
        if key == bytes(KEY_BYTES) and initial_timestamp == 0:
            self._use(None, 0)
            if self.path is not None:
                self.path.unlink(missing_ok=True)
            return "Signing: key removed, not signing"
        self.streams.clear()  # frames signed with the old key are not the new key's streams
        self._use(key, max(initial_timestamp, wall_timestamp(), self.timestamp()))
        self.save()
        return "Signing: key set" + ("" if self.enabled else " (MAV_SIGN_CFG is 0: not signing)")

    def set_enabled(self, enabled: bool) -> None:
        """MAV_SIGN_CFG changed: applies at once to every link."""
        self.enabled, self._no_key_said = enabled, False

    def total(self) -> Drops:
        """The frames dropped on all links."""
        return sum((ls.drops for ls in self.links.values()), Drops())

    def drop_unsigned(self, link: int) -> None:
        """An unsigned message that reached the MAVLink module while signing is active (not
        through ``admit``): dropped and counted."""
        self.links[link].count("unsigned")

    def poll(self, t: float) -> list[str]:
        """At sim time t: what to say (MAV_SIGN_CFG = 1 without a key, once; the frames dropped
        since the last report, at most every REPORT_PERIOD_S); the counters to ``on_drops`` if a
        frame was dropped since the last poll; saves the timestamp now and then."""
        out = []
        if self.dropped:
            self.dropped, self._unreported = False, True
            if self.on_drops is not None:
                self.on_drops(t, [self.links[link].drops for link in sorted(self.links)])
        if self.enabled and self.key is None and not self._no_key_said:
            self._no_key_said = True
            out.append("Signing: MAV_SIGN_CFG=1 but no key: not signing")
        if self._unreported and t >= self._next_report:
            total = self.total()
            new = total - self._reported
            out.append(f"Signing: dropped {new.unsigned} unsigned, {new.bad} bad, {new.replayed} replayed")
            self._reported, self._next_report, self._unreported = total, t + REPORT_PERIOD_S, False
        if self.key is not None and time.monotonic() - self._saved_at >= SAVE_PERIOD_S:
            self.save()
        return out

    def _use(self, key: bytes | None, timestamp: int) -> None:
        self.key = key
        for ls in self.links.values():
            ls._set_key(key, timestamp)

    def _load(self) -> tuple[bytes, int] | None:
        assert self.path is not None
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            key, stamp = parse_key(data["key"]), int(data["timestamp"])
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{self.path}: not a signing key file ({e})") from None
        return key, max(stamp, wall_timestamp())

    def save(self) -> None:
        """The key and our timestamp to the key file (atomically, mode 0600); a failed write
        is left for the next save."""
        self._saved_at = time.monotonic()
        if self.path is None or self.key is None:
            return
        text = json.dumps({"key": self.key.hex(), "timestamp": self.timestamp()})
        tmp = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name, suffix=".tmp")  # mode 0600
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except OSError:
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
