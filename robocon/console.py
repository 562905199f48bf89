"""How the command line talks to a person: whether to colour, and the progress of a recording.

Colour follows the usual conventions: `--color always|never` decides; with `--color auto` (the
default) a non-empty NO_COLOR turns it off (no-color.org), else a non-empty FORCE_COLOR turns it
on (force-color.org), else each stream is coloured when it is a terminal.

Progress goes to stderr: on a terminal a bar (rich) with the percentage, the simulated seconds
per real second and the time left, kept below the robots' streamed prints; elsewhere (a CI log, a
file) one line every 10 % of the match, so a long recording is never silent. A batch shows its
progress the same way, in matches (BatchProgress).
"""

from __future__ import annotations

import io
import os
import shutil
import sys
import time
from typing import Callable, TextIO

from robocon.spawn import ctrl_c_to_the_main_thread

# rich is imported only where a bar is drawn: every other command starts faster without it.

COLOR_CHOICES = ("auto", "always", "never")


def colour_setting(choice: str | None, environ=os.environ) -> bool | None:
    """True (always colour), False (never) or None (colour a stream if it is a terminal), from the
    --color choice and the environment."""
    if choice == "always":
        return True
    if choice == "never":
        return False
    if environ.get("NO_COLOR"):
        return False
    if environ.get("FORCE_COLOR"):
        return True
    return None


def colours(setting: bool | None, stream: TextIO) -> bool:
    """Whether to colour what goes to `stream` under `setting` (see colour_setting)."""
    return setting if setting is not None else is_terminal(stream)


def is_terminal(stream: TextIO) -> bool:
    """Whether `stream` is a terminal that can show colour and a bar (not TERM=dumb)."""
    try:
        return stream.isatty() and os.environ.get("TERM") != "dumb"
    except (AttributeError, ValueError):
        return False


def _clock(seconds: float) -> str:
    minutes, secs = divmod(int(seconds + 0.5), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}"


class Progress:
    """The progress of a recording on stderr (a bar on a terminal, else a line every 10 %).

    update(done, total) takes simulated seconds; close() removes the bar. While the bar shows, a
    line for the terminal goes through above(line, err), which prints it above the bar.
    Everything is written with write(text), which must not raise if stderr has gone (a closed
    pipe, a hung-up terminal): the command line's robust output.
    """

    def __init__(self, colour: bool, write: Callable[[str], object], stdout_is_terminal: bool,
                 terminal: bool | None = None):
        self.colour = colour
        self.write = write
        self.stdout_is_terminal = stdout_is_terminal
        self.terminal = is_terminal(sys.stderr) if terminal is None else terminal
        self.started = time.monotonic()
        self._bar = None
        self._task = None
        self._tenths = 0
        self._first: tuple[float, float] | None = None  # (time, done) of the first update

    def update(self, done: float, total: float) -> None:
        if self.terminal:
            self._draw(done, total)
        else:
            self._line(done, total)

    def above(self, line: str, err: bool) -> bool:
        """Print `line` (ANSI colours allowed) above the bar and return True, if a bar shows on
        the terminal the line is for (stderr, or stdout on a terminal); else False: the caller
        prints it where it goes."""
        if self._bar is None or not (err or self.stdout_is_terminal):
            return False
        from rich.text import Text

        self._bar.console.print(Text.from_ansi(line), soft_wrap=True, highlight=False, markup=False)
        return True

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    # -- off a terminal: a line every 10 % -----------------------------------------------------------

    def _line(self, done: float, total: float) -> None:
        rate = self._rate(done)
        tenths = int(10 * done / total + 1e-9) if total > 0 else 10
        if tenths <= self._tenths:
            return
        self._tenths = tenths
        eta = (total - done) / rate if rate > 0 else 0.0
        percent = 100 * done / total if total > 0 else 100
        self.write(f"robocon: {percent:.0f}% ({self._amounts(done, total, rate)}, ETA {_clock(eta)})\n")

    def _amounts(self, done: float, total: float, rate: float) -> str:
        """What a line off a terminal says between the percentage and the ETA."""
        return f"{done:.0f} of {total:.0f} s simulated, {rate:.1f} sim-s/s"

    def _rate(self, done: float) -> float:
        """Simulated seconds per real second: since the first update (the child's start-up is
        not simulating), or since the start if this is the first."""
        now = time.monotonic()
        if self._first is None:
            self._first = (now, done)
        t0, d0 = self._first
        if now - t0 > 0.05 and done > d0:
            return (done - d0) / (now - t0)
        return done / max(now - self.started, 1e-6)

    # -- on a terminal: a bar ------------------------------------------------------------------------

    def _draw(self, done: float, total: float) -> None:
        if self._bar is None:
            self._start(total)
        self._bar.update(self._task, completed=done, total=total)

    def _start(self, total: float) -> None:
        from rich.console import Console
        from rich.progress import Progress as Bar
        from rich.progress import TextColumn, TimeRemainingColumn

        console = Console(file=_Through(self.write), force_terminal=True, no_color=not self.colour,
                          color_system="auto" if self.colour else None, highlight=False,
                          width=shutil.get_terminal_size().columns)
        # No redirection of sys.stdout: click writes to the stream's buffer, past rich's proxy;
        # the robots' lines come through above() instead.
        self._bar = Bar(*self._columns(), TextColumn("ETA"), TimeRemainingColumn(),
                        console=console, transient=True, redirect_stdout=False, redirect_stderr=False)
        self._task = self._bar.add_task("progress", total=total, **self._fields())
        with ctrl_c_to_the_main_thread():   # the bar's refresh thread (a batch starts processes later)
            self._bar.start()

    def _columns(self) -> list:
        """The bar's columns before the ETA."""
        from rich.progress import BarColumn, TaskProgressColumn, TextColumn

        return [TextColumn("recording"), BarColumn(), TaskProgressColumn(),
                TextColumn("{task.completed:>4.0f}/{task.total:.0f} s"), _rate_column()]

    def _fields(self) -> dict:
        """The values the bar's columns show besides its progress (task.fields)."""
        return {}


class BatchProgress(Progress):
    """The progress of a batch on stderr, as a recording's (a bar on a terminal, else a line
    every 10 %), in matches: done of the total, how many failed, matches per minute, ETA.

    done(done, kept, failed) is called as each match ends (done counts the `kept` matches from
    before, which the rate does not); running(fraction) as the matches in progress advance (the
    sum of their fractions done), which moves the bar between two ends but not the lines.
    """

    def __init__(self, total: int, colour: bool, write: Callable[[str], object], terminal: bool | None = None):
        super().__init__(colour, write, stdout_is_terminal=False, terminal=terminal)
        self.total = total
        self.finished = 0
        self.failed = 0
        self._shown = 0.0       # the bar never goes back (rich's rate counts only steps forward)

    def done(self, done: int, kept: int, failed: int) -> None:
        self.finished, self.failed = done, failed
        self._first = (self.started, kept)   # the rate: matches run here, since the start
        self.update(done, self.total)

    def running(self, fraction: float) -> None:
        if self.terminal:
            self._draw(min(self.finished + fraction, self.total), self.total)

    def _draw(self, done: float, total: float) -> None:
        self._shown = max(self._shown, done)
        super()._draw(self._shown, total)
        self._bar.update(self._task, finished=self.finished, failed=self.failed)

    def _amounts(self, done: float, total: float, rate: float) -> str:
        return f"{done:.0f} of {total:.0f} matches, {self.failed} failed, {60 * rate:.1f} matches/min"

    def _columns(self) -> list:
        from rich.progress import BarColumn, TaskProgressColumn, TextColumn

        return [TextColumn("batch"), BarColumn(), TaskProgressColumn(),
                TextColumn("{task.fields[finished]:>3d}/{task.total:.0f} matches, {task.fields[failed]} failed"),
                _rate_column(per_minute=True)]

    def _fields(self) -> dict:
        return {"finished": self.finished, "failed": self.failed}


class _Through(io.TextIOBase):
    """A text stream for rich's console that writes with the command line's write(text)."""

    def __init__(self, write: Callable[[str], object]):
        self._write = write

    def write(self, text: str) -> int:
        self._write(text)
        return len(text)

    def isatty(self) -> bool:
        return True


def _rate_column(per_minute: bool = False):
    """A bar column of simulated seconds per real second (or matches per minute), as rich
    estimates the task's speed."""
    from rich.progress import ProgressColumn
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task) -> Text:
            speed, unit = task.speed, "sim-s/s"
            if per_minute:
                speed, unit = None if speed is None else 60 * speed, "matches/min"
            return Text(f"  ... {unit}" if speed is None else f"{speed:5.1f} {unit}", style="progress.data.speed")

    return Rate()
