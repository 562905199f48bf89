"""Whether `robocon verify` may run a match file's programs: yours run, anyone else's are asked for.

Re-simulating a match runs the programs the file carries, on this computer, like any script
from whoever sent the file. A file you recorded yourself holds your own programs: `robocon
record` (and `run`) remember the SHA-256 of every file they finish, in a small list in the user's
state folder ($ROBOCON_STATE_DIR, else $XDG_STATE_HOME/robocon, else ~/.local/state/robocon).
For any other file verify says what will happen and asks; without a terminal to ask on it
refuses unless told --yes.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from robocon.formats.errors import RoboconError

STATE_DIR = "ROBOCON_STATE_DIR"
_LIST = "recorded.sha256"
_KEEP = 10_000    # digests kept (the newest)


class NoConsent(RoboconError):
    """verify was not allowed to run a file's programs (exit status 2)."""


def state_dir() -> Path:
    """The folder of robocon's per-user state."""
    if os.environ.get(STATE_DIR):
        return Path(os.environ[STATE_DIR])
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "robocon"


def digest(path) -> str:
    """The SHA-256 of a file (read in pieces)."""
    sha = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            sha.update(block)
    return sha.hexdigest()


def remember(path) -> None:
    """Note that this user recorded the file at `path` (best effort: a read-only home is no error)."""
    try:
        folder = state_dir()
        folder.mkdir(parents=True, exist_ok=True)
        listing = folder / _LIST
        known = listing.read_text().split() if listing.exists() else []
        known = [d for d in known if len(d) == 64][-(_KEEP - 1):] + [digest(path)]
        tmp = listing.with_name(listing.name + f".{os.getpid()}")
        tmp.write_text("\n".join(known) + "\n")
        os.replace(tmp, listing)
    except OSError:
        pass


def recorded_here(path) -> bool:
    """Whether this user recorded exactly this file (its bytes) with robocon."""
    try:
        listing = (state_dir() / _LIST).read_text().split()
        return digest(path) in listing
    except OSError:
        return False


def warning(name: str, programs: list[str], confinement: list[str]) -> str:
    """What verify tells the user before running someone else's programs."""
    shown = ", ".join(programs[:6]) + (f" and {len(programs) - 6} more" if len(programs) > 6 else "")
    lines = [f"{name} was not recorded on this computer by you. Verifying it runs the programs it holds "
             f"({shown or 'none named'}) on this computer, like any script from the person who sent it."]
    if confinement:
        lines.append("They run confined: " + "; ".join(confinement) + ".")
    else:
        lines.append("This computer cannot confine them: they could read, change or delete your files "
                     "and use the network.")
    return "\n".join(lines)


def ask(name: str, programs: list[str], confinement: list[str], *, yes: bool, interactive: bool, confirm) -> None:
    """Raise NoConsent unless the user agrees (or said --yes); `confirm(text) -> bool` asks on
    the terminal, and is called only when `interactive`."""
    if yes:
        return
    if not interactive:
        raise NoConsent(f"{name}: not recorded on this computer: verifying it would run its programs here "
                        "like any script from its sender; there is no terminal to ask on, so nothing was run "
                        "(`robocon verify --yes` runs them)")
    if not confirm(warning(name, programs, confinement) + "\nRun them?"):
        raise NoConsent(f"{name}: not verified: you did not agree to run its programs")
