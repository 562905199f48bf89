"""The kernel's Landlock (Linux 5.13+), called through ctypes: a process restricts itself, and
every process it starts, to the files its rules allow.

Three system calls, documented in the kernel's userspace-api/landlock (their numbers are the same
on every architecture): landlock_create_ruleset makes a ruleset that handles some access rights
(anything it handles is refused unless a rule allows it), landlock_add_rule allows some of them
beneath a folder (or on a file), landlock_restrict_self enforces the ruleset on the calling thread
for good (after prctl(PR_SET_NO_NEW_PRIVS), which it requires). Each kernel speaks an ABI version;
a ruleset handles what that version knows (ABI 2 adds REFER, 3 TRUNCATE, 5 IOCTL_DEV), and from
ABI 6 it also scopes abstract UNIX sockets: none outside the ruleset's own processes can be reached.

Written here rather than taken from PyPI: the `landlock` package has only development releases
(1.0.0.dev0-dev5), and this is all of it robocon needs.
"""

from __future__ import annotations

import ctypes
import enum
import os

_CREATE_RULESET, _ADD_RULE, _RESTRICT_SELF = 444, 445, 446
_PR_SET_NO_NEW_PRIVS = 38
_CREATE_RULESET_VERSION = 1 << 0
_RULE_PATH_BENEATH = 1
_SCOPE_ABSTRACT_UNIX_SOCKET = 1 << 0


class Access(enum.IntFlag):
    """File system access rights (LANDLOCK_ACCESS_FS_*)."""

    EXECUTE = 1 << 0
    WRITE_FILE = 1 << 1
    READ_FILE = 1 << 2
    READ_DIR = 1 << 3
    REMOVE_DIR = 1 << 4
    REMOVE_FILE = 1 << 5
    MAKE_CHAR = 1 << 6
    MAKE_DIR = 1 << 7
    MAKE_REG = 1 << 8
    MAKE_SOCK = 1 << 9
    MAKE_FIFO = 1 << 10
    MAKE_BLOCK = 1 << 11
    MAKE_SYM = 1 << 12
    REFER = 1 << 13        # ABI 2
    TRUNCATE = 1 << 14     # ABI 3
    IOCTL_DEV = 1 << 15    # ABI 5


# The rights a rule on a file (not a folder) may carry.
FILE_ACCESS = Access.EXECUTE | Access.WRITE_FILE | Access.READ_FILE | Access.TRUNCATE | Access.IOCTL_DEV


class _RulesetAttr(ctypes.Structure):
    _fields_ = [("handled_access_fs", ctypes.c_uint64), ("handled_access_net", ctypes.c_uint64),
                ("scoped", ctypes.c_uint64)]


class _PathBeneathAttr(ctypes.Structure):
    _layout_ = "ms"   # with _pack_: what Python 3.14 asks for a packed struct (earlier ones ignore it)
    _pack_ = 1        # the kernel's struct is packed: 12 bytes
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


class LandlockError(OSError):
    """A Landlock call failed."""


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _call(libc, name: str, *args) -> int:
    ctypes.set_errno(0)
    result = libc.syscall(*args) if name != "prctl" else libc.prctl(*args)
    if result < 0:
        err = ctypes.get_errno()
        raise LandlockError(err, f"{name}: {os.strerror(err)}")
    return result


def abi_version() -> int:
    """The kernel's Landlock ABI version; 0 if it has none (too old, not built in, disabled)."""
    try:
        libc = _libc()
        version = libc.syscall(ctypes.c_long(_CREATE_RULESET), None, ctypes.c_size_t(0),
                               ctypes.c_uint32(_CREATE_RULESET_VERSION))
    except (OSError, AttributeError):
        return 0
    return max(int(version), 0)


def handled(abi: int) -> Access:
    """Every file system right the kernel of ABI version `abi` knows."""
    rights = Access(0)
    for right in Access:
        known = {Access.REFER: 2, Access.TRUNCATE: 3, Access.IOCTL_DEV: 5}.get(right, 1)
        if abi >= known:
            rights |= right
    return rights


class Ruleset:
    """A ruleset that refuses every file system right the kernel knows unless a rule allows it
    (and, from ABI 6, any abstract UNIX socket outside it); `apply()` enforces it on this process."""

    def __init__(self):
        self.abi = abi_version()
        if self.abi < 1:
            raise LandlockError(0, "this kernel has no Landlock")
        self.access = handled(self.abi)
        self.scoped = self.abi >= 6
        attr = _RulesetAttr(int(self.access), 0, _SCOPE_ABSTRACT_UNIX_SOCKET if self.scoped else 0)
        self._libc = _libc()
        self._fd = _call(self._libc, "landlock_create_ruleset", ctypes.c_long(_CREATE_RULESET), ctypes.byref(attr),
                         ctypes.c_size_t(ctypes.sizeof(attr)), ctypes.c_uint32(0))

    def allow(self, path: str, access: Access | None = None) -> None:
        """Allow `access` (default: every right) beneath the folder `path`, or on the file `path`
        (file rights only); rights this kernel does not know are left out."""
        access = self.access if access is None else access & self.access
        if not os.path.isdir(path):
            access &= FILE_ACCESS
        fd = os.open(path, os.O_PATH | os.O_CLOEXEC)
        try:
            rule = _PathBeneathAttr(int(access), fd)
            _call(self._libc, "landlock_add_rule", ctypes.c_long(_ADD_RULE), ctypes.c_int(self._fd),
                  ctypes.c_int(_RULE_PATH_BENEATH), ctypes.byref(rule), ctypes.c_uint32(0))
        finally:
            os.close(fd)

    def apply(self) -> None:
        """Enforce the ruleset on this thread and all it starts, for good."""
        try:
            _call(self._libc, "prctl", ctypes.c_int(_PR_SET_NO_NEW_PRIVS), ctypes.c_ulong(1), ctypes.c_ulong(0),
                  ctypes.c_ulong(0), ctypes.c_ulong(0))
            _call(self._libc, "landlock_restrict_self", ctypes.c_long(_RESTRICT_SELF), ctypes.c_int(self._fd),
                  ctypes.c_uint32(0))
        finally:
            os.close(self._fd)
