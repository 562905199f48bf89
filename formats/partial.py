"""NAME.partial: where a match file is written until it is whole, and how it becomes NAME.

Created exclusively (a second recording, a planted link or folder are refused, never written
through), published by an fsynced rename of the very file that was written. Apart from
MatchWriter (formats.writer), the recording process (robocon.recorder) uses these: it writes the
file without importing the writer's encoders (or numpy).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO

from .mcapwriter import McapWriter

# Chunks end where flush() (every simulated second) or finish() ends them, or where a second's
# records pass this many bytes (four robots flooding their prints): a reader then never holds
# more than one such chunk (formats.reader.MAX_CHUNK).
_CHUNK_SIZE = 16 << 20


def partial_path(path: str | Path) -> Path:
    """Where the match file `path` is written until it is whole: NAME.partial beside NAME."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


def create_partial(path: str | Path) -> BinaryIO:
    """Open a new file at `path` for writing, exclusively: FileExistsError if anything is there
    already (another recording's file, a folder, or a symbolic link, which is never followed).
    It is open for reading too, so that its writer can check what is on disk (os.pread)."""
    flags = (os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
             | getattr(os, "O_CLOEXEC", 0))
    return os.fdopen(os.open(path, flags, 0o644), "wb")


def mcap_writer(stream: BinaryIO) -> McapWriter:
    """The MCAP writer of a match file on `stream`: chunks of _CHUNK_SIZE, zstd, every index
    (mcap's Writer's bytes, formats.mcapwriter)."""
    return McapWriter(stream, chunk_size=_CHUNK_SIZE)


def publish(file: BinaryIO, partial: Path, path: Path) -> Path:
    """Make a finished NAME.partial the match file: fsync and close `file`, rename `partial` to
    `path`, fsync the folder. Refuses (OSError) if `partial` is no longer the file written."""
    try:
        file.flush()
        os.fsync(file.fileno())
        written = os.fstat(file.fileno())
    finally:
        file.close()
    there = os.lstat(partial)
    if (there.st_dev, there.st_ino) != (written.st_dev, written.st_ino):
        raise OSError(f"{partial.name} was replaced while it was being written")
    os.replace(partial, path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return path
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
    return path
