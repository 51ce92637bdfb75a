"""The log folder's check at start: every console script that writes logs proves it can before
it starts anything (a read-only, uncreatable or full folder is one line and exit 2, not a
traceback at the first write or a log lost at the end)."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def check_log_dir(path: str | os.PathLike) -> Path:
    """Create the folder if needed and write a byte into a scratch file there (removed again);
    returns the folder. ValueError naming the folder and the cause if that fails."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"log directory {folder}: not a directory")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder, prefix=".write-check-") as f:
            f.write(b"\0")
            f.flush()
            os.fsync(f.fileno())  # a full disk may accept the byte into the page cache only
    except OSError as e:
        raise ValueError(f"log directory {folder}: {e.strerror or e}") from None
    return folder
