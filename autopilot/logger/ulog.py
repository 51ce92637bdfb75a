"""Streaming ULog writer (PX4's log format, https://docs.px4.io/main/en/dev_log/ulog_file_format.html).

File layout: header (magic, version 1, start timestamp), then the definitions section
(FLAG_BITS first, INFO, initial PARAMETER, one FORMAT per topic), then the data section
(ADD_LOGGED_MSG per topic, DATA, LOGGING, changed PARAMETER). Topics are unpadded structs
whose first field is `uint64_t timestamp` (µs). The definitions end at the first
ADD_LOGGED_MSG, so every topic is added before the first `write`, `log` or `set_param`.

Records go out whole through `coax_cli.logfile.FlushingFile` (background thread, wall clock, at
least every `flush_interval_s`), so the file on disk always parses with pyulog, up to a truncated
tail; the definitions are written at once when the data section begins. A failed write stops
the log (warned once, `on_write_error`), keeping what was written readable (coax_cli/logfile.py).
"""
from __future__ import annotations

import enum
import numbers
import os
import re
import struct
from collections.abc import Callable, Sequence

import numpy as np

from coax_cli.logfile import LogFile, WriteErrorHandler

_MAGIC = b"ULog\x01\x12\x35"
_VERSION = 1
_MAX_PAYLOAD = 0xFFFF  # message size is a uint16

# ULog type name -> struct code (little-endian, unpadded)
_CODES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
          "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
          "bool": "?"}
_FIELD_TYPE = re.compile(r"(\w+)(?:\[([1-9]\d*)\])?")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_HEADER = struct.Struct("<HB")  # message size (payload bytes), message type
_UINT32_INFO = {"ver_sw_release", "ver_os_release"}  # PX4's uint32_t info keys; other ints: int32_t


class LogLevel(enum.IntEnum):
    """Syslog levels of a LOGGING message (written as the ASCII digit, as PX4 does)."""
    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


def _message(msg_type: str, payload: bytes) -> bytes:
    if len(payload) > _MAX_PAYLOAD:
        raise ValueError(f"ULog '{msg_type}' message of {len(payload)} B exceeds {_MAX_PAYLOAD} B")
    return _HEADER.pack(len(payload), ord(msg_type)) + payload


def _key_value(type_name: str, key: str, value: bytes) -> bytes:
    """Payload of INFO and PARAMETER messages: uint8 key length, "type key", raw value."""
    key_bytes = f"{type_name} {key}".encode()
    if not _NAME.fullmatch(key) or len(key_bytes) > 0xFF:
        raise ValueError(f"invalid or too long ULog key {key!r}")
    return bytes([len(key_bytes)]) + key_bytes + value


def _info(key: str, value: str | int) -> bytes:
    if isinstance(value, str):
        text = value.encode()
        return _message("I", _key_value(f"char[{len(text)}]", key, text))
    if isinstance(value, numbers.Integral):
        type_name = "uint32_t" if key in _UINT32_INFO else "int32_t"
        return _message("I", _key_value(type_name, key, struct.pack("<" + _CODES[type_name], value)))
    raise TypeError(f"info {key!r}: expected str or int, got {type(value).__name__}")


def _param_type(value: int | float) -> str:
    if isinstance(value, numbers.Integral):
        return "int32_t"
    if isinstance(value, numbers.Real):
        return "float"
    raise TypeError(f"parameter value must be int or float, got {type(value).__name__}")


def _parameter(name: str, type_name: str, value: int | float) -> bytes:
    return _message("P", _key_value(type_name, name, struct.pack("<" + _CODES[type_name], value)))


def _flag_bits() -> bytes:
    """FLAG_BITS: no compat/incompat flags set, no appended data."""
    return _message("B", bytes(16) + bytes(3 * 8))


def _parse_fields(topic: str, fields: list[tuple[str, str]]) -> tuple[str, str, list[str]]:
    """-> (FORMAT field list, struct codes, flat field names as readers list them)."""
    fmt, codes, flat = ["uint64_t timestamp;"], ["Q"], []
    seen = {"timestamp"}
    for name, type_str in fields:
        match = _FIELD_TYPE.fullmatch(type_str)
        if not match or match[1] not in _CODES:
            raise ValueError(f"{topic}.{name}: unsupported type {type_str!r} "
                             f"(one of {sorted(_CODES)}, optionally with [N])")
        if not _NAME.fullmatch(name) or name in seen:
            raise ValueError(f"{topic}: invalid or repeated field name {name!r}")
        seen.add(name)
        count = int(match[2] or 0)
        fmt.append(f"{type_str} {name};")
        codes.append(f"{count}{_CODES[match[1]]}" if count else _CODES[match[1]])
        flat += [f"{name}[{i}]" for i in range(count)] if count else [name]
    if 2 + struct.calcsize("<" + "".join(codes)) > _MAX_PAYLOAD:
        raise ValueError(f"topic {topic!r}: a sample exceeds {_MAX_PAYLOAD} B")
    return "".join(fmt), "".join(codes), flat


class Topic:
    """One logged topic instance; `write` appends one sample (a DATA message)."""

    def __init__(self, name: str, multi_id: int, msg_id: int, codes: str, field_names: list[str],
                 append: Callable[[bytes], None]):
        self.name, self.multi_id, self.msg_id = name, multi_id, msg_id
        self.field_names = field_names  # flat, after `timestamp`: arrays as name[0], name[1], ...
        self._pack = struct.Struct("<HBH" + codes).pack
        self._size = 2 + struct.calcsize("<" + codes)  # msg_id + fields
        self._append = append  # swapped by the writer when it seals and when it closes

    def write(self, timestamp_us: int, values: Sequence = ()) -> None:
        """Log one sample: timestamp in µs (int), `values` flat in field order (arrays
        expanded), e.g. a list, tuple or 1-D numpy array of len(field_names)."""
        if type(values) is np.ndarray:
            values = values.tolist()  # python scalars pack twice as fast as numpy ones
        self._append(self._pack(self._size, 68, self.msg_id, timestamp_us, *values))  # 68: 'D'

    def __repr__(self) -> str:
        return f"Topic({self.name!r}, multi_id={self.multi_id}, fields={self.field_names})"


class UlogWriter(LogFile):
    """Streaming ULog writer.

    `info`: INFO messages (str -> char[N], int -> int32_t, uint32_t for ver_sw_release and
    ver_os_release), e.g. sys_name, ver_hw, ver_sw, sys_uuid. `params`: initial parameters
    (int -> int32_t, float -> float). `start_time_us`: the header's timestamp (µs, same clock
    as the samples). Flushing: by wall clock, at least every `flush_interval_s` seconds.
    `on_write_error`: told once, with the warning's text, when a write fails (the log stops).
    """

    def __init__(self, path: str | os.PathLike, start_time_us: int = 0,
                 info: dict[str, str | int] | None = None,
                 params: dict[str, int | float] | None = None, flush_interval_s: float = 1.0,
                 on_write_error: WriteErrorHandler | None = None):
        head = [_MAGIC + bytes([_VERSION]) + struct.pack("<Q", start_time_us), _flag_bits()]
        head += [_info(k, v) for k, v in (info or {}).items()]
        self._param_types = {k: _param_type(v) for k, v in (params or {}).items()}
        head += [_parameter(k, self._param_types[k], v) for k, v in (params or {}).items()]
        super().__init__(path, flush_interval_s, on_write_error)
        self._sink.append(b"".join(head))
        self._topics: list[Topic] = []
        self._formats: dict[str, str] = {}  # topic name -> its FORMAT field list
        self._sealed = False  # True once the data section has begun

    def add_topic(self, name: str, fields: list[tuple[str, str]], multi_id: int = 0) -> Topic:
        """Define a topic: `fields` as (name, type) pairs, types int8_t..uint64_t, float,
        double, bool, optionally arrays like "float[3]"; `uint64_t timestamp` comes first.
        `multi_id` numbers instances of one topic (same fields). Only before the first write."""
        self._check_open()
        if self._sealed:
            raise RuntimeError(f"cannot add topic {name!r}: the data section has begun "
                               "(add every topic before the first write, log or set_param)")
        if not _NAME.fullmatch(name):
            raise ValueError(f"invalid topic name {name!r}")
        if any(t.name == name and t.multi_id == multi_id for t in self._topics):
            raise ValueError(f"topic {name!r} instance {multi_id} already added")
        if not 0 <= multi_id <= 0xFF:
            raise ValueError(f"multi_id must be 0..255, got {multi_id}")
        fmt, codes, flat = _parse_fields(name, fields)
        if name not in self._formats:
            self._formats[name] = fmt
            self._sink.append(_message("F", f"{name}:{fmt}".encode()))
        elif self._formats[name] != fmt:
            raise ValueError(f"topic {name!r}: instances must have the same fields")
        topic = Topic(name, multi_id, len(self._topics), codes, flat, self._seal_and_append)
        self._topics.append(topic)
        return topic

    def log(self, level: LogLevel | int, text: str, timestamp_us: int) -> None:
        """Log a text message (LOGGING) at a syslog level 0..7, timestamp in µs."""
        self._begin_data()
        level = LogLevel(level)
        self._sink.append(_message("L", struct.pack("<BQ", ord("0") + level, timestamp_us)
                                   + text.encode()))

    def set_param(self, name: str, value: int | float) -> None:
        """Log a changed parameter. ULog parameter messages carry no time: readers date the
        change by the last sample before it. A known parameter keeps its type."""
        self._begin_data()
        type_name = self._param_types.setdefault(name, _param_type(value))
        self._sink.append(_parameter(name, type_name, value))

    def close(self) -> None:
        for topic in self._topics:
            topic._append = _closed
        super().close()

    def _begin_data(self) -> None:
        self._check_open()
        if not self._sealed:
            self._seal()

    def _seal(self) -> None:
        """End the definitions: subscribe every topic (ADD_LOGGED_MSG), write the definitions at
        once (no later overflow of the queue can lose them) and open the fast path."""
        self._sealed = True
        self._sink.append(b"".join(
            _message("A", struct.pack("<BH", t.multi_id, t.msg_id) + t.name.encode())
            for t in self._topics))
        self._sink.flush()
        for topic in self._topics:
            topic._append = self._sink.append

    def _seal_and_append(self, record: bytes) -> None:
        self._seal()
        self._sink.append(record)


def _closed(record: bytes) -> None:
    raise ValueError("UlogWriter is closed")
