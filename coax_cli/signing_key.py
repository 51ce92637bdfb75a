"""``--signing-key FILE`` of ``coax-autopilot run`` and ``coax-sim run``: the MAVLink 2 signing
key, 64 hex characters (whitespace around allowed), in a file only its owner may read."""
from __future__ import annotations

import os
import stat

from autopilot.mavlink.signing import parse_key
from coax_cli.command import InputError


def read_key_file(path: str) -> bytes:
    """The 32-byte key in the file at path; InputError (one line) if it cannot be read, is
    readable or writable by group or others (mode & 0o077), or is not 64 hex characters."""
    try:
        with open(path, "rb") as f:
            mode = os.fstat(f.fileno()).st_mode
            if not stat.S_ISREG(mode):
                raise InputError(f"--signing-key {path}: not a regular file")
            if mode & 0o077:
                raise InputError(f"--signing-key {path}: readable by others (mode {stat.S_IMODE(mode):04o}); "
                                 f"chmod 600 {path}")
            text = f.read().decode("ascii")
    except OSError as e:
        raise InputError(f"--signing-key {path}: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"--signing-key {path}: a signing key is 64 hex characters") from None
    try:
        return parse_key(text)
    except ValueError as e:
        raise InputError(f"--signing-key {path}: {e}") from None
