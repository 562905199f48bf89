"""A disk cache of Python 2 translations, so that a program is translated once, not at every
recording and every `verify` of it: the syntax stage (python2_syntax, with fissix) is the slow
part of loading a Python 2 program, and importing fissix costs as much again.

An entry is found by the SHA-256 of the source together with everything else that decides its
translation: fissix's version, Python's, and the text of the syntax stage itself (python2_syntax.py
and python2_parser.py). A change to any of them is a miss, never a stale translation; so is an
entry that cannot be read or does not have the shape of a translation. Nothing that goes wrong
here stops a program loading: the cache is then simply not used.

Where: $ROBOCON_CACHE_DIR if it is set (set but empty: no cache), else $XDG_CACHE_HOME/robocon or
~/.cache/robocon; where that cannot be made or written (a read-only home), a private folder of
this user's in the temporary folder; where neither can, no cache. A folder is used only if this
user owns it and nobody else may write to it. fissix keeps its grammar tables there too.

The environment and the file functions are read here, at import, before any match: during a
match, robot code sees its own fixed environment and robot-aware file functions, and a
translation runs in a robot's turn.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.resources
import json
import os
import stat
import sys
from pathlib import Path

FORMAT = 1             # of an entry; part of its key
MAX_ENTRIES = 2000     # more than this, and the oldest half go


def _candidates(env) -> tuple[Path, ...]:
    setting = env.get("ROBOCON_CACHE_DIR")
    if setting is not None:
        return (Path(setting).absolute(),) if setting else ()
    xdg, home = env.get("XDG_CACHE_HOME"), os.path.expanduser("~")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path(home) / ".cache" if os.path.isabs(home) else None
    private = Path(env.get("TMPDIR") or "/tmp").absolute() / f"robocon-{os.getuid()}"
    return (private,) if base is None else (base / "robocon", private)


_CANDIDATES = _candidates(os.environ)
_UID = os.getuid()
_open, _replace, _mkdir, _lstat, _stat, _unlink, _listdir, _access, _getpid = (
    open, os.replace, os.mkdir, os.lstat, os.stat, os.unlink, os.listdir, os.access, os.getpid)
# What the translation is made by: the syntax stage's own text (a change to it misses every entry).
_TRANSLATOR = hashlib.sha256(b"".join(
    importlib.resources.files("robocon.engine").joinpath(name).read_bytes()
    for name in ("python2_syntax.py", "python2_parser.py"))).hexdigest()


def _private_folder(folder: Path) -> bool:
    """Make `folder` (and its parents) if need be; whether this user owns it, may write to it,
    and nobody else may."""
    missing = []
    path = folder
    while True:
        try:
            _lstat(path)
            break
        except FileNotFoundError:
            if path.parent == path:
                return False
            missing.append(path)
            path = path.parent
        except OSError:
            return False
    try:
        for path in reversed(missing):
            try:
                _mkdir(path, 0o700)
            except FileExistsError:
                pass
        info = _lstat(folder)
    except OSError:
        return False
    return (stat.S_ISDIR(info.st_mode) and info.st_uid == _UID and not info.st_mode & 0o022
            and _access(folder, os.W_OK | os.X_OK))


@functools.lru_cache(maxsize=None)
def folder(name: str) -> Path | None:
    """robocon's cache folder `name` (made if need be), or None where there can be none."""
    for base in _CANDIDATES:
        if _private_folder(base / name):
            return base / name
    return None


@functools.lru_cache(maxsize=1)
def _key_head() -> bytes:
    from robocon.engine.python2 import PRINT

    try:
        fissix = importlib.metadata.version("fissix")
    except importlib.metadata.PackageNotFoundError:
        fissix = "none"
    return f"robocon python2 {FORMAT} {_TRANSLATOR} {PRINT} fissix {fissix} python {sys.version}\0".encode()


class TranslationCache:
    """Stage-1 translations (Python 3 text, line map, __future__ features) on disk in `folder`;
    folder None: nothing is kept."""

    def __init__(self, folder: Path | None):
        self.folder = folder

    @staticmethod
    def key(source: str) -> str:
        """The entry's name: what decides the translation, hashed."""
        return hashlib.sha256(_key_head() + source.encode("utf-8", "surrogatepass")).hexdigest()

    def get(self, source: str) -> tuple[str, list[int], frozenset] | None:
        """The translation of `source`, or None if there is none (or none that can be read)."""
        if self.folder is None:
            return None
        try:
            with _open(self.folder / (self.key(source) + ".json"), "rb") as f:
                entry = json.loads(f.read())
            text, lines, features = entry["text"], entry["lines"], entry["features"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if not isinstance(text, str) or not isinstance(features, list) or not all(isinstance(f, str) for f in features):
            return None
        n = text.count("\n") + 2
        if lines is None:
            lines = list(range(n))
        elif not (isinstance(lines, list) and len(lines) == n and all(type(v) is int for v in lines)):
            return None
        return text, lines, frozenset(features)

    def put(self, source: str, translation: tuple[str, list[int], frozenset]) -> None:
        """Keep the translation of `source` (quietly not, if it cannot be written)."""
        if self.folder is None:
            return
        text, lines, features = translation
        identity = lines == list(range(len(lines)))
        data = json.dumps({"text": text, "lines": None if identity else lines, "features": sorted(features)})
        name = self.key(source) + ".json"
        part = self.folder / f".{name}.{_getpid()}"
        try:
            with _open(part, "w", encoding="ascii") as f:   # json.dumps escapes everything else
                f.write(data)
            _replace(part, self.folder / name)
            self._prune()
        except OSError:
            try:
                _unlink(part)
            except OSError:
                pass

    def _prune(self) -> None:
        names = [n for n in _listdir(self.folder) if n.endswith(".json")]
        if len(names) <= MAX_ENTRIES:
            return
        aged = []
        for n in names:
            try:
                aged.append((_stat(self.folder / n).st_mtime, n))
            except OSError:
                pass
        for _, n in sorted(aged)[: len(aged) - MAX_ENTRIES // 2]:
            try:
                _unlink(self.folder / n)
            except OSError:
                pass


@functools.lru_cache(maxsize=1)
def default() -> TranslationCache:
    """The cache translations use (see the module docstring for where it is)."""
    return TranslationCache(folder("python2"))


NONE = TranslationCache(None)   # no cache: every translation is made afresh
