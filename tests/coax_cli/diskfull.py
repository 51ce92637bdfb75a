"""A disk that fills up under a log writer: its file takes ``room`` more bytes, then every
write fails with ENOSPC, as a full disk's does (a partial write first, then the error)."""
import errno
import os


class FullDisk:
    """Stands in for a writer's raw file (``FileIO``)."""

    def __init__(self, raw, room: int):
        self.raw, self.room, self.failed_writes = raw, room, 0

    def write(self, data) -> int:
        if self.room == 0:
            self.failed_writes += 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(data), self.room)
        self.room -= n
        return self.raw.write(data[:n])

    @property
    def closed(self) -> bool:
        return self.raw.closed

    def close(self) -> None:
        self.raw.close()


def fill_disk(writer, room: int) -> FullDisk:
    """From now on, ``writer`` (a coax_cli.logfile.LogFile or FlushingFile) finds ``room`` bytes
    left on its disk."""
    sink = getattr(writer, "_sink", writer)
    disk = FullDisk(sink._file, room)
    sink._file = disk
    return disk
