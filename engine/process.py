"""What a robot program sees of its process (SPEC 3): the same on every machine, from every folder.

Each robot runs as if it were the only program on its robot, started as `python main.py` in its
own folder: `sys.argv` is `["main.py"]`, `os.getcwd()` and `__file__` name that folder by the
fixed virtual path /robot, `os.environ` is a small fixed environment and `os.getpid()` a fixed
number per robot. Paths it opens relative to its folder, or under /robot, are served by its
`Folder`: a file is read from the program's real folder once per match and recorded in the match
file (so `verify` replays it from the file alone, even after the file on disk is gone); what the
program writes stays in the simulation, its own, for the rest of the match.

`patches.patched()` installs the robot-aware `open`, `os.stat`, `os.listdir`... that call into
here; outside a robot, and for absolute paths elsewhere on the machine, they are the real ones.
"""

from __future__ import annotations

import errno
import io
import os
import posixpath
import stat as stat_mode
import sys
import types
import zlib
from pathlib import Path

from robocon.formats.units import EPOCH_NS, NS
from robocon.robot.context import current_context

VIRTUAL_ROOT = "/robot"
FIRST_PID = 1000            # robot in zone z runs as process FIRST_PID + z
ENVIRON = {
    "HOME": "/root",
    "LANG": "C.UTF-8",
    "PATH": "/usr/local/bin:/usr/bin:/bin",
    "PWD": VIRTUAL_ROOT,
    "TZ": "UTC",
    "USER": "root",
}
SYS_PATH = [VIRTUAL_ROOT, "/usr/lib/python3.11", "/usr/lib/python3.11/lib-dynload",
            "/usr/local/lib/python3.11/dist-packages", "/usr/lib/python3/dist-packages"]
EXECUTABLE = "/usr/bin/python3"
MAX_FILE_BYTES = 16 << 20   # a data file larger than this is not embedded (nor readable)
_MTIME = EPOCH_NS // NS     # every file's times: the match's epoch


class DataFiles:
    """The program folders' files as this match saw them, shared by its robots.

    A path (relative to the match's base folder) is looked up on the disk the first time any
    robot touches it, and what was found, a file's bytes or a folder's names, is written to the
    match file then (`sink.file`). Given `recorded` (what a match file holds: path -> bytes or a
    list of names), the disk is never read: the re-simulation sees exactly what the recording saw.
    """

    def __init__(self, base_dir: Path, sink, recorded: dict | None = None):
        self.base_dir = Path(base_dir)
        self.sink = sink
        self.recorded = recorded
        self._seen: dict[str, bytes | list | None] = {}

    def get(self, t_ns: int, zone: int, path: str):
        """A file's bytes, a folder's sorted names, or None if there is nothing at `path`."""
        if path in self._seen:
            return self._seen[path]
        if self.recorded is not None:
            found = self.recorded.get(path)
        else:
            found = self._from_disk(path)
        self._seen[path] = found
        if found is not None:
            self.sink.file(t_ns, zone, path, found)
        return found

    def _from_disk(self, path: str):
        real = self.base_dir / path
        try:
            if real.is_dir():
                return sorted(os.listdir(real))
            if real.is_file():
                if real.stat().st_size > MAX_FILE_BYTES:
                    raise OSError(errno.EFBIG, f"larger than the {MAX_FILE_BYTES >> 20} MB a match "
                                  "file embeds", path)
                return real.read_bytes()
        except (OSError, ValueError) as exc:
            if isinstance(exc, OSError) and exc.errno == errno.EFBIG:
                raise
        return None


class Folder:
    """One robot's view of its program's folder, at VIRTUAL_ROOT: files as found (DataFiles),
    overlaid by what this robot wrote, renamed or removed during the match."""

    def __init__(self, files: DataFiles, prefix: str, ctx):
        """prefix: the program's folder relative to the match's base folder, POSIX ("" or "bots")."""
        self.files = files
        self.prefix = prefix
        self.ctx = ctx
        self.written: dict[str, bytes | None] = {}   # rel -> bytes, or None once removed
        self.made: set[str] = set()                   # folders this robot created
        self.removed: set[str] = set()                # folders this robot removed
        self._noted = False                           # told the program its writes stay here

    # -- paths --------------------------------------------------------------------------------
    def locate(self, path) -> str | None:
        """`path` relative to the folder ("" for the folder itself), or None if it is not ours (an
        open file descriptor, or an absolute path elsewhere on the machine). A relative path that
        climbs out of the folder is refused: nothing outside it would be the same elsewhere."""
        if isinstance(path, int) and not isinstance(path, bool):
            return None
        raw = os.fspath(path)
        text = os.fsdecode(raw) if isinstance(raw, bytes) else raw
        if text.startswith("/"):
            norm = posixpath.normpath(text)
            if norm == VIRTUAL_ROOT:
                return ""
            if not norm.startswith(VIRTUAL_ROOT + "/"):
                return None
            return norm[len(VIRTUAL_ROOT) + 1:]
        norm = posixpath.normpath(text) if text else text
        if norm == ".":
            return ""
        if not norm or norm == ".." or norm.startswith("../"):
            if not norm:
                raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), text)
            raise PermissionError(errno.EACCES, "outside the program's folder: a robot program reads "
                                  "and writes files in its own folder only", text)
        return norm

    def virtual(self, rel: str) -> str:
        return VIRTUAL_ROOT if not rel else f"{VIRTUAL_ROOT}/{rel}"

    def _match_path(self, rel: str) -> str:
        return posixpath.normpath(posixpath.join(self.prefix, rel)) if (self.prefix or rel) else "."

    def _found(self, rel: str):
        """bytes (a file), a list of names (a folder) or None, as this robot sees it now."""
        if rel in self.written:
            return self.written[rel]
        if rel in self.made:
            return []
        if any(rel == r or rel.startswith(r + "/") for r in self.removed):
            return None
        return self.files.get(self.ctx.clock, self.ctx.zone, self._match_path(rel))

    def _is_folder(self, rel: str) -> bool:
        return not rel or isinstance(self._found(rel), list)

    def _error(self, code: int, path) -> OSError:
        cls = {errno.ENOENT: FileNotFoundError, errno.EISDIR: IsADirectoryError, errno.ENOTDIR: NotADirectoryError,
               errno.EEXIST: FileExistsError}.get(code, OSError)
        return cls(code, os.strerror(code), os.fspath(path) if not isinstance(path, int) else path)

    # -- what os and open do ------------------------------------------------------------------
    def stat(self, rel: str, path) -> os.stat_result:
        found = [] if not rel else self._found(rel)
        if found is None:
            raise self._error(errno.ENOENT, path)
        if isinstance(found, list):
            mode, size = stat_mode.S_IFDIR | 0o755, 4096
        else:
            mode, size = stat_mode.S_IFREG | 0o644, len(found)
        ino = zlib.crc32(rel.encode("utf-8", "surrogateescape")) + 2
        t = _MTIME
        return os.stat_result((mode, ino, 2049, 1, 0, 0, size, t, t, t,
                               float(t), float(t), float(t), t * NS, t * NS, t * NS))

    def listdir(self, rel: str, path) -> list[str]:
        found = self._found(rel)
        if found is None:
            raise self._error(errno.ENOENT, path)
        if not isinstance(found, list):
            raise self._error(errno.ENOTDIR, path)
        names = set(found)
        for other in list(self.written) + list(self.made) + list(self.removed):
            if posixpath.dirname(other) == rel:
                names.add(posixpath.basename(other))
        return sorted(n for n in names if self._found(posixpath.join(rel, n) if rel else n) is not None)

    def open(self, rel: str, path, mode="r", buffering=-1, encoding=None, errors=None, newline=None):
        kinds = set(mode)
        if len(kinds) != len(mode) or not kinds <= set("rwaxbt+") or len(kinds & set("rwax")) != 1 \
                or {"b", "t"} <= kinds:
            raise ValueError(f"invalid mode: {mode!r}")
        binary = "b" in kinds
        if binary and (encoding is not None or errors is not None or newline is not None):
            raise ValueError("binary mode doesn't take an encoding, errors or newline argument")
        found = self._found(rel)
        if isinstance(found, list):
            raise self._error(errno.EISDIR, path)
        if "r" in kinds and found is None:
            raise self._error(errno.ENOENT, path)
        if "x" in kinds and found is not None:
            raise self._error(errno.EEXIST, path)
        if found is None and not self._is_folder(posixpath.dirname(rel)):
            raise self._error(errno.ENOENT, path)
        readable = "r" in kinds or "+" in kinds
        writable = bool(kinds & set("wax")) or "+" in kinds
        start = b"" if kinds & set("wx") else (found or b"")
        store = (lambda data: self._write(rel, data)) if writable else None
        buf = _MemoryFile(start, readable, writable, store, os.fspath(path) if not isinstance(path, int) else path)
        if "a" in kinds:
            buf.seek(0, io.SEEK_END)
        if writable and "w" in kinds or "x" in kinds:
            self._write(rel, b"")
        if binary:
            return buf
        text = io.TextIOWrapper(buf, encoding=encoding or "utf-8", errors=errors, newline=newline,
                                line_buffering=buffering == 1, write_through=True)
        text.mode = mode
        return text

    def _write(self, rel: str, data: bytes):
        if not self._noted:
            self._noted = True
            self.ctx.warn(f"{self.virtual(rel)}: files a program writes are kept in the simulation for "
                          "this match only, not saved to disk")
        self.written[rel] = data

    def remove(self, rel: str, path):
        found = self._found(rel)
        if found is None:
            raise self._error(errno.ENOENT, path)
        if isinstance(found, list):
            raise self._error(errno.EISDIR, path)
        self.written[rel] = None

    def rename(self, rel: str, path, to_rel: str, to_path):
        found = self._found(rel)
        if found is None:
            raise self._error(errno.ENOENT, path)
        if isinstance(found, list):
            raise PermissionError(errno.EPERM, "renaming a folder is not supported in the simulator",
                                  os.fspath(path))
        if not self._is_folder(posixpath.dirname(to_rel)):
            raise self._error(errno.ENOENT, to_path)
        if isinstance(self._found(to_rel), list):
            raise self._error(errno.EISDIR, to_path)
        self.written[to_rel] = found
        self.written[rel] = None

    def mkdir(self, rel: str, path):
        if not rel or self._found(rel) is not None:
            raise self._error(errno.EEXIST, path)
        if not self._is_folder(posixpath.dirname(rel)):
            raise self._error(errno.ENOENT, path)
        self.removed.discard(rel)
        self.made.add(rel)

    def rmdir(self, rel: str, path):
        if not rel:
            raise PermissionError(errno.EBUSY, "the program's own folder cannot be removed", os.fspath(path))
        found = self._found(rel)
        if found is None:
            raise self._error(errno.ENOENT, path)
        if not isinstance(found, list):
            raise self._error(errno.ENOTDIR, path)
        if self.listdir(rel, path):
            raise OSError(errno.ENOTEMPTY, os.strerror(errno.ENOTEMPTY), os.fspath(path))
        self.made.discard(rel)
        self.removed.add(rel)

    def scandir(self, rel: str, path):
        shown = os.fspath(path) if path is not None else "."
        as_bytes = isinstance(shown, bytes)
        entries = []
        for name in self.listdir(rel, path):
            child = posixpath.join(rel, name) if rel else name
            full = posixpath.join(os.fsdecode(shown), name)
            entries.append(_Entry(self, child, os.fsencode(name) if as_bytes else name,
                                  os.fsencode(full) if as_bytes else full))
        return _ScandirIterator(entries)


class _MemoryFile(io.BytesIO):
    """A file of the program's folder, open: its bytes in memory, stored back on flush and close."""

    def __init__(self, data: bytes, readable: bool, writable: bool, store, name):
        super().__init__(data)
        self._readable, self._writable, self._store = readable, writable, store
        self.name = name

    def readable(self):
        return self._readable

    def writable(self):
        return self._writable

    def _check(self, ok, what):
        if self.closed:
            raise ValueError("I/O operation on closed file.")
        if not ok:
            raise io.UnsupportedOperation(f"not {what}")

    def read(self, size=-1):
        self._check(self._readable, "readable")
        return super().read(size)

    def read1(self, size=-1):
        self._check(self._readable, "readable")
        return super().read1(size)

    def readinto(self, b):
        self._check(self._readable, "readable")
        return super().readinto(b)

    def readline(self, size=-1):
        self._check(self._readable, "readable")
        return super().readline(size)

    def write(self, b):
        self._check(self._writable, "writable")
        return super().write(b)

    def truncate(self, size=None):
        self._check(self._writable, "writable")
        return super().truncate(size)

    def flush(self):
        super().flush()
        if self._store is not None:
            self._store(self.getvalue())

    def close(self):
        if not self.closed and self._store is not None:
            self._store(self.getvalue())
        super().close()


class _Entry:
    """What os.scandir yields for an entry of the program's folder."""

    def __init__(self, folder: Folder, rel: str, name, path):
        self._folder, self._rel = folder, rel
        self.name, self.path = name, path

    def is_dir(self, *, follow_symlinks=True):
        return isinstance(self._folder._found(self._rel), list)

    def is_file(self, *, follow_symlinks=True):
        return isinstance(self._folder._found(self._rel), bytes)

    def is_symlink(self):
        return False

    def stat(self, *, follow_symlinks=True):
        return self._folder.stat(self._rel, self.path)

    def inode(self):
        return self.stat().st_ino

    def __fspath__(self):
        return self.path

    def __repr__(self):
        return f"<DirEntry {self.name!r}>"


class _ScandirIterator:
    def __init__(self, entries):
        self._it = iter(entries)

    def __iter__(self):
        return self

    def __next__(self):
        return next(self._it)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._it = iter(())


class ProcessView:
    """One robot's process as its program sees it."""

    def __init__(self, ctx, files: DataFiles, main: str):
        """main: the program's path relative to the match's base folder, POSIX."""
        prefix = posixpath.dirname(main)
        self.name = posixpath.basename(main)
        self.argv = [self.name]
        self.environ = dict(ENVIRON)
        self.pid = FIRST_PID + ctx.zone
        self.folder = Folder(files, prefix, ctx)
        self.sys = _sys_view(self.argv)
        self.streams: dict[str, object] = {}   # sys.stdout & co. as the program assigned them
        self.signals: dict[int, object] = {}   # signal number -> the handler the program set
        self.wakeup_fd = -1                    # what signal.set_wakeup_fd() last got

    def file_of(self, rel_to_base: str) -> str:
        """The `__file__` of one of the program's modules, given its path relative to the base."""
        prefix = self.folder.prefix
        rel = posixpath.relpath(rel_to_base, prefix) if prefix else rel_to_base
        return self.folder.virtual(rel)


STREAMS = ("stdin", "stdout", "stderr")


def _stream(name: str) -> property:
    """sys.<name> as the running robot sees it: what it assigned, else the real module's (during a
    match the robot-aware stream of patches.py, which writes to the robot's log). A robot's
    __stdout__ & co. are its original streams, so `sys.stdout = sys.__stdout__` goes back to
    its log, not to the terminal."""
    real = name.strip("_")

    def get(module):
        ctx = current_context()
        if ctx is not None and ctx.process is not None:
            own = ctx.process.streams
            return own[name] if name in own else vars(sys)[real]
        found = vars(module)
        return found[name] if name in found else vars(sys)[name]

    def set_(module, value):
        ctx = current_context()
        if ctx is not None and ctx.process is not None:
            ctx.process.streams[name] = value
        else:
            vars(module)[name] = value

    def delete(module):
        ctx = current_context()
        if ctx is not None and ctx.process is not None:
            ctx.process.streams[name] = None   # gone: what it prints goes nowhere
        else:
            del vars(module)[name]

    return property(get, set_, delete)


class SysModule(types.ModuleType):
    """The type of a robot's `sys`, and of the real `sys` while a match runs (patches.py sets
    it): each robot's sys.stdin, stdout and stderr are its own, so a program that assigns them,
    directly or through contextlib.redirect_stdout, changes its own output and nobody else's.
    Python's print() reads the real module's entry, the robot-aware stream, which passes a
    robot's writes on to the stream it assigned."""


for _name in STREAMS:
    setattr(SysModule, _name, _stream(_name))
    setattr(SysModule, f"__{_name}__", _stream(f"__{_name}__"))
# A program that prints type(sys) sees Python's own: <class 'module'>.
SysModule.__module__, SysModule.__name__, SysModule.__qualname__ = "builtins", "module", "module"


def _sys_view(argv: list[str]) -> types.ModuleType:
    """A robot's `sys`: its own argv, path and executable; everything else is the real module's
    (a name the program sets on it stays its own, so it cannot swap another robot's streams)."""
    view = SysModule("sys", sys.__doc__)
    view.argv = argv
    view.orig_argv = ["python3", *argv]
    view.path = list(SYS_PATH)
    view.executable = EXECUTABLE
    view.__getattr__ = lambda name: getattr(sys, name)
    return view
