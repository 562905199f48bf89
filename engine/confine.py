"""confine(): the box a stranger's programs run in when `robocon verify` re-simulates their file.

A match file carries its programs' source; re-simulating it runs them, like any script from the
file's sender. The supervised child that does it (watchdog, memory cap, contained faults) is
confined before the first program is loaded, where the platform allows:

- Linux, Landlock (kernel 5.13+; engine/landlock.py calls it): the child may read only the
  Python installation (the interpreter's prefixes, the folders on sys.path, the system's shared
  libraries, a few devices) and may read and write only its own temporary folder: no file of the
  mentor's can be read, written or deleted, even through a symlink. From kernel 6.12 (Landlock
  ABI 6) it also reaches no abstract UNIX socket outside the box.
- Linux, seccomp (the `pyseccomp` package over libseccomp): no socket() at all, so no network and
  no local (AF_UNIX) socket either: Landlock does not cover abstract socket names (before its ABI
  6, kernel 6.12), through which a program could talk to any process of the mentor's that listens
  on one. socketpair() still makes two ends that talk only to each other (asyncio's event loop
  needs one), but not of datagrams (a datagram end may send to any named socket). No signal to
  any process but itself, no ptrace, no io_uring.
- Elsewhere (macOS, Windows) nothing more than the supervised child: `available()` says so and
  verify tells the user before asking for consent.

Once applied, a confinement cannot be lifted by the process or its children. A program that
tries gets PermissionError (files) or OSError (sockets) like any refused operation. Confining
imports modules (these packages, ctypes, the translator's grammar): the caller takes them out of
sys.modules again, so that a program finds the interpreter as `record` leaves it (an import costs
simulated time, and a program can look at sys.modules).
"""

from __future__ import annotations

import errno
import importlib.util
import os
import socket
import sys
from pathlib import Path

# Where the shared libraries and the few other files the interpreter itself opens live.
_SYSTEM_READ = ("/usr/lib", "/usr/lib64", "/usr/local/lib", "/lib", "/lib64", "/etc/ld.so.cache",
                "/etc/localtime", "/usr/share/zoneinfo", "/dev/zero", "/dev/urandom", "/dev/random")
_SYSTEM_WRITE = ("/dev/null",)   # writing there is harmless, and programs do (sys.stdout = open(os.devnull))


class ConfinementError(RuntimeError):
    """The platform offers a confinement that could not be applied."""


def _landlock():
    if not sys.platform.startswith("linux"):
        return None
    from robocon.engine import landlock

    return landlock if landlock.abi_version() >= 1 else None  # 0: too old a kernel, or disabled


def _seccomp():
    if not sys.platform.startswith("linux"):
        return None
    try:
        import pyseccomp
    except (ImportError, OSError):  # OSError: no libseccomp on this machine
        return None
    return pyseccomp


def available() -> list[str]:
    """What this machine confines a re-simulation with, in words (empty: nothing)."""
    out = []
    if _landlock() is not None:
        out.append("no file outside its temporary folder can be written, nor read outside it and the "
                   "Python installation (Landlock)")
    if _seccomp() is not None:
        out.append("no network, nor any socket to this computer's other programs (seccomp)")
    return out


def read_only_paths() -> list[str]:
    """The folders and files a confined child may read: the Python installation and what the
    interpreter needs of the system."""
    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(os.path.realpath(sys.executable))}
    paths.update(p for p in sys.path if p and os.path.isabs(p))
    for name in ("robocon", "robocon.engine", "robocon.robot", "robocon.formats", "robocon.configs"):
        try:  # where the package is (an editable install maps each to its own folder)
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            continue
        for folder in (spec.submodule_search_locations or []) if spec is not None else []:
            paths.add(os.path.realpath(folder))
    paths.update(_SYSTEM_READ)
    paths.update(_SYSTEM_WRITE)
    paths.add(f"/proc/{os.getpid()}")  # its own /proc entry, not the mentor's other processes
    paths.update(_translator_caches())
    return sorted(p for p in paths if os.path.exists(p))


def _translator_caches() -> list[str]:
    """The folders the Python 2 translator reads: fissix's grammar tables (where
    engine/python2_syntax.py keeps them: robocon's cache folder, else fissix's own) and robocon's
    kept translations (engine/python2_cache.py), made now if they are not there yet. A confined
    process may only read them; what it cannot keep there it makes afresh."""
    try:
        import fissix

        from robocon.engine import python2_cache, python2_syntax  # noqa: F401  (makes the tables)
    except Exception:
        return []
    folders = [str(fissix.CACHE_DIR)]
    kept = python2_cache.default().folder
    if kept is not None:
        folders.append(str(kept))
    return folders


def confine(folder: str | Path) -> list[str]:
    """Confine this process (every thread, and what it starts) to `folder` (read and write) and
    the Python installation (read), without network: what `available()` lists. Returns what was
    applied. Both mechanisms are loaded before either is applied (loading libseccomp looks for it
    with tools the file rules then forbid)."""
    folder = os.path.realpath(folder)
    landlock, seccomp = _landlock(), _seccomp()
    applied = []
    syscalls = None
    if seccomp is not None:
        try:
            syscalls = seccomp.SyscallFilter(defaction=seccomp.ALLOW)
            syscalls.set_attr(seccomp.Attr.CTL_TSYNC, 1)
            refused = seccomp.ERRNO(errno.EACCES)
            syscalls.add_rule(refused, "socket")
            syscalls.add_rule(refused, "socketpair", seccomp.Arg(0, seccomp.NE, socket.AF_UNIX))
            syscalls.add_rule(refused, "socketpair", seccomp.Arg(1, seccomp.MASKED_EQ, 0xf, socket.SOCK_DGRAM))
            for call in ("kill", "tkill", "tgkill"):
                syscalls.add_rule(refused, call, seccomp.Arg(0, seccomp.NE, os.getpid()))
            for call in ("ptrace", "process_vm_readv", "process_vm_writev", "io_uring_setup"):
                syscalls.add_rule(refused, call)
        except Exception as exc:
            raise ConfinementError(f"the seccomp filter could not be built: {exc}") from exc
    if landlock is not None:
        A = landlock.Access
        try:
            rules = landlock.Ruleset()
            for path in read_only_paths():
                if path in _SYSTEM_WRITE:
                    rules.allow(path, A.READ_FILE | A.WRITE_FILE | A.TRUNCATE)
                else:
                    rules.allow(path, A.READ_FILE | A.READ_DIR | A.EXECUTE)  # a file's: read, execute
            rules.allow(folder)
            rules.apply()
        except Exception as exc:
            raise ConfinementError(f"Landlock could not be applied: {exc}") from exc
        applied.append("landlock")
    if syscalls is not None:
        try:
            syscalls.load()
        except Exception as exc:
            raise ConfinementError(f"the seccomp filter could not be loaded: {exc}") from exc
        applied.append("seccomp")
    return applied
