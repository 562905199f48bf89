"""The `robocon` command line (SPEC 8).

Exit status: 0 success, 1 failure (e.g. the wall-clock backstop), 2 bad usage or bad input
(one line, no traceback), 130 interrupted. Every error of robocon's own (formats.errors.RoboconError:
a bad config, a bad match file, a port in use, nothing recorded...) is shown and mapped to its
exit status in one place, _Commands.invoke.

Every text that comes from a match file or a program (prints, program and file names, error
messages, notes) passes through terminal_safe before it reaches the terminal: a file from a
stranger cannot send the terminal an escape sequence (window title, clipboard, clearing...).
"""

from __future__ import annotations

import errno
import json
import os
import signal
import sys
from pathlib import Path
from typing import Callable

import click

import robocon
from robocon.formats.errors import RoboconError
from robocon.formats.records import RobotStatus, Status, Stream
from robocon.formats.text import terminal_safe
from robocon.console import COLOR_CHOICES, BatchProgress, Progress, colour_setting, colours, is_terminal as _is_terminal
from robocon.formats.units import NS, TEAM_NAMES, TEAMS

ROTATE_CHOICES = ("none", "rotations", "all")

# Exit status of a recording ended by a signal: 128 + its number, as a shell reports it.
SIGNAL_EXIT = {getattr(signal, name): 128 + int(getattr(signal, name))
               for name in ("SIGINT", "SIGHUP", "SIGTERM") if hasattr(signal, name)}
_NO_ARGS = getattr(click.exceptions, "NoArgsIsHelpError", ())  # click >= 8.2


class BadInput(RoboconError):
    """Bad usage the command line itself finds (exit status 2)."""


class _Commands(click.Group):
    """The command group: every error is one line on stderr, `robocon: error: ...`, and an exit
    status: a RoboconError from any command its own, a usage error (an unknown option, a bad
    value) 2. Every command also takes --color (see robocon.console)."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            status = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except _NO_ARGS as exc:  # `robocon` alone: the help, as click shows it
            exc.show()
            sys.exit(exc.exit_code)
        except click.UsageError as exc:
            where = exc.ctx.command_path if exc.ctx is not None else "robocon"
            click.echo(f"robocon: error: {exc.format_message().rstrip('.')} (see '{where} --help')", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            click.echo(f"robocon: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        sys.exit(status if isinstance(status, int) else 0)  # a Ctrl-C (click.Abort) goes on to main()

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except RoboconError as exc:
            click.echo(f"robocon: error: {terminal_safe(exc)}", err=True)
            ctx.exit(exc.exit_status)

    def add_command(self, cmd, name=None):
        cmd.params.append(_color_option())
        super().add_command(cmd, name)


def _set_colour(ctx, param, value):
    """--color: the colour setting of this command's context (click.echo and the progress follow it);
    on the group also the environment's (NO_COLOR, FORCE_COLOR), which a command's --color overrides."""
    if value is not None or ctx.parent is None:
        ctx.color = colour_setting(value)


def _color_option() -> click.Option:
    return click.Option(["--color"], type=click.Choice(COLOR_CHOICES), default=None, expose_value=False,
                        callback=_set_colour, is_eager=True,
                        help="Colour: auto (on a terminal; NO_COLOR, FORCE_COLOR), always or never.")


def _show_version(ctx, param, value):
    """--version: robocon's and the versions that decide a match file's bytes."""
    if not value or ctx.resilient_parsing:
        return
    from robocon.engine.match import runtime_versions

    runtime = runtime_versions()
    click.echo(f"robocon {robocon.__version__}")
    click.echo(f"Python {runtime['python']}, pymunk {runtime['pymunk']}, numpy {runtime['numpy']}, "
               f"fissix {runtime['fissix']} (a match file's bytes depend on these versions too)")
    ctx.exit(0)


def _check_writable(output: str, what: str = "the match file") -> None:
    """Refuse an output path whose folder does not exist or cannot be written, before simulating."""
    folder = Path(output).absolute().parent
    if not folder.is_dir():
        raise BadInput(f"{output}: cannot write {what}: no such folder {folder.name!r}")
    if not os.access(folder, os.W_OK):
        raise BadInput(f"{output}: cannot write {what}: the folder is not writable")
    if Path(output).is_dir():
        raise BadInput(f"{output}: cannot write {what}: it is a folder")


def _demo_match() -> Path:
    from robocon import examples

    return examples.path("demo.toml")


class _Output:
    """stdout and stderr that a closed pipe (`robocon record | head`) or a hung-up terminal
    cannot break: once writing to one fails, it goes to os.devnull and the recording goes on."""

    def __init__(self):
        self.lost = {False: False, True: False}     # err -> that stream is gone

    def echo(self, text: str = "", err: bool = False, nl: bool = True, color: bool | None = None) -> None:
        if self.lost[err]:
            return
        try:
            click.echo(text, err=err, nl=nl, color=color)
        except OSError as exc:
            if exc.errno not in (errno.EPIPE, errno.EIO, errno.EBADF, errno.EINVAL, errno.ENXIO, None):
                raise
            self.lose(err)

    def lose(self, err: bool) -> None:
        """Send that stream to os.devnull from now on (the interpreter's last flush included)."""
        self.lost[err] = True
        stream = sys.stderr if err else sys.stdout
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass


def _print_line(to_stderr: bool, colour: bool, out: _Output, progress: Progress | None):
    """on_print for a batch of robot prints: each with its zone and time, above the progress bar."""
    def on_print(lines):
        for t_ns, zone, stream, text in lines:
            text = terminal_safe(text)
            prefix = f"[{zone} {t_ns / NS:7.3f}]"
            if colour:
                prefix = click.style(prefix, fg=TEAM_NAMES[zone], bold=True)
                if stream == Stream.TRACEBACK:
                    text = click.style(text, fg="red")
            line = f"{prefix} {text}"
            if progress is None or not progress.above(line, to_stderr):
                out.echo(line, err=to_stderr, color=colour)

    return on_print


def _score_table(summary: dict) -> str:
    rows = [f"{'team':<8}{'score':>6}  robot"]
    robots = {r["zone"]: r for r in summary["robots"]}
    for team in TEAMS:
        robot = robots.get(team)
        if robot is None:
            who = "-"
        else:
            status = robot["status"]
            if status == RobotStatus.FINISHED:
                status += f" (exit code {robot.get('exit_code')})"
            elif status == RobotStatus.CRASHED and robot.get("error"):
                err = robot["error"]
                status += f": {err['type']} at {err['file']}:{err['line']}"
            who = terminal_safe(f"{robot['program']}  {status}")
        rows.append(f"{team} {TEAM_NAMES[team]:<6}{summary['scores'][str(team)]:>6}  {who}")
    return "\n".join(rows)


def _headline(summary: dict, path) -> str:
    if summary.get("complete", True):
        state = "complete"
    else:
        state = f"{summary.get('status', 'incomplete')} at {summary.get('recorded_until', 0):.2f} s"
    return terminal_safe(f"{path}: {summary['duration']:g} s match, seed {summary['seed']}, {state}")


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True, callback=_show_version,
              help="Show robocon's version and the Python, pymunk, numpy and fissix versions, then exit.")
def cli():
    """robocon: simulate Hills Road RoboCon 2019 "Gold Rush" matches.

    \b
    robocon new my-team             the example robots and a match.toml, to start from
    robocon record my_robot.py      simulate a 180 s match, write match.mcap
    robocon replay match.mcap       watch it in the browser
    robocon run my_robot.py         record at real-time pace, watching live
    robocon info match.mcap         what happened in a match file
    robocon export match.mcap       one HTML page of it that plays offline, to send
    robocon verify match.mcap       re-simulate it from the file alone and compare
    robocon diff a.mcap b.mcap      the first moment two attempts part, and what differs
    robocon batch a.py b.py --seeds 0-99 --rotate   many matches, a results table

    Tab completion: eval "$(_ROBOCON_COMPLETE=bash_source robocon)" in ~/.bashrc (zsh:
    zsh_source in ~/.zshrc; fish: fish_source).
    """


cli.params.append(_color_option())  # the group's own --color (each command has one too)


def _match_options(command):
    """The options `record` and `run` share: which match, and where its file goes."""
    options = [
        click.argument("programs", nargs=-1, type=click.Path(dir_okay=False)),
        click.option("--match", "match_file", type=click.Path(dir_okay=False), help="A match file (TOML)."),
        click.option("--seed", type=int, help="The match seed (overrides the match file)."),
        click.option("--duration", type=click.FloatRange(min=0, min_open=True), help="Match length in seconds."),
        click.option("-o", "--output", default="match.mcap", show_default=True, type=click.Path(dir_okay=False),
                     help="Where to write the match file."),
        click.option("--json", "as_json", is_flag=True, help="Print one JSON summary on stdout, nothing else."),
        click.option("-q", "--quiet", is_flag=True, help="Do not stream the robots' prints."),
        click.option("--wall-limit", default=10.0, show_default=True, type=click.FloatRange(min=0.1),
                     help="Seconds one robot turn may take (CPU time, or waiting in one call) before the "
                          "recording is aborted."),
        click.option("--memory-limit", default=2048, show_default=True, type=click.IntRange(min=64),
                     help="Megabytes the robots may allocate, an equal share each (a robot over its "
                          "share gets a MemoryError; the simulator keeps its own reserve)."),
        click.option("--untrusted", is_flag=True,
                     help="Refuse robot code what would reach the simulator or the other robots (gc, "
                          "ctypes, inspect, frames...): for teams that do not trust each other. Raises the "
                          "bar; not a security boundary (README, Trust)."),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def _load(programs, match_file, seed, duration, output, untrusted=False):
    """The MatchConfig the options describe (ConfigError or BadInput if it cannot be)."""
    from robocon.engine.config import load_match, match_from_programs, with_overrides

    if programs and match_file:
        raise BadInput("give robot programs or --match, not both")
    if programs:
        match = match_from_programs(list(programs), Path.cwd())
    else:
        match = load_match(match_file if match_file else _demo_match())
    match = with_overrides(match, seed=seed, duration=duration, untrusted=untrusted)
    _check_writable(output)
    return match


def _clear(progress: Progress | None) -> None:
    if progress is not None:
        progress.close()


def _record(match, output, as_json, quiet, wall_limit, memory_limit, pace=None, progress_bar=True):
    """Record under supervision, streaming prints and progress; print the result; exit status.

    Whatever happens to its terminal or its readers (Ctrl-C, a hang-up, SIGTERM, stdout closed),
    the recording's file is finished; a signal ends the match there (exit status 128 + signal).
    """
    out = _Output()
    for note in match.warnings:
        out.echo(f"robocon: warning: {terminal_safe(note)}", err=True)
    setting = click.get_current_context().color
    progress = Progress(colours(setting, sys.stderr), write=lambda text: out.echo(text, err=True, nl=False),
                        stdout_is_terminal=not as_json and _is_terminal(sys.stdout)) if progress_bar else None
    on_print = None if quiet else _print_line(as_json, colours(setting, sys.stderr if as_json else sys.stdout), out,
                                              progress)
    signals = []

    def on_signal(signum):
        signals.append(signum)
        if hasattr(signal, "SIGHUP") and signum == signal.SIGHUP:
            out.lost[False] = out.lost[True] = True    # the terminal is gone: say nothing more

    def on_warning(text):
        line = f"robocon: warning: {terminal_safe(text)}"
        if progress is None or not progress.above(line, True):
            out.echo(line, err=True)

    from robocon.supervisor import OutputRefused, RecordingFailed, record as supervised_record

    try:
        outcome = supervised_record(match, output, on_print=on_print,
                                    on_progress=progress.update if progress is not None else None,
                                    wall_limit=wall_limit, memory_limit=memory_limit * 1024**2, pace=pace,
                                    on_signal=on_signal, on_warning=on_warning)
    except OutputRefused as exc:
        _clear(progress)
        out.echo(f"robocon: error: {terminal_safe(exc)}", err=True)
        return 2
    except RecordingFailed as exc:
        _clear(progress)
        out.echo(f"robocon: error: {terminal_safe(exc)}", err=True)
        return SIGNAL_EXIT.get(signals[0], 1) if signals else 1
    finally:
        _clear(progress)

    from robocon import consent
    from robocon.formats.summary import summarize_result

    result = outcome.result
    consent.remember(outcome.path)  # your own recording: verify runs it without asking
    # The summary from the result the recording ended with, not from reading the file back (a
    # flood of prints makes that file large).
    summary = summarize_result(result, match.seed if result.seed is None else result.seed,
                               match.duration if result.duration is None else result.duration)
    if as_json:
        out.echo(json.dumps(summary))
    else:
        out.echo(_headline(summary, output))
        out.echo(_score_table(summary))
    if result.status == Status.INTERRUPTED:
        out.echo(f"robocon: interrupted at {result.recorded_until:.2f} s; {output} holds the match up to then", err=True)
        return SIGNAL_EXIT.get(signals[0], 130) if signals else 130
    if result.status == Status.ABORTED:
        out.echo(f"robocon: aborted: {terminal_safe(result.abort.message)}; {output} holds the match up to then", err=True)
        return 1
    return 0


@cli.command()
@_match_options
def record(programs, match_file, seed, duration, output, as_json, quiet, wall_limit, memory_limit, untrusted):
    """Simulate a match headless, as fast as possible, and write its file.

    PROGRAMS take zones 0, 1, ... with the default robot config. With neither programs nor
    --match, records the bundled demo: four example robots.
    """
    match = _load(programs, match_file, seed, duration, output, untrusted)
    sys.exit(_record(match, output, as_json, quiet, wall_limit, memory_limit))


@cli.command()
@_match_options
@click.option("--speed", default=1.0, show_default=True, type=click.FloatRange(min=0.1, max=16),
              help="Simulated seconds per real second.")
@click.option("--host", default="127.0.0.1", show_default=True, help="Address the viewer listens on.")
@click.option("--port", default=8080, show_default=True, type=int, help="Viewer port (0: any free port).")
@click.option("--open", "open_browser", is_flag=True, help="Open the viewer in the web browser.")
def run(programs, match_file, seed, duration, output, as_json, quiet, wall_limit, memory_limit, untrusted, speed,
        host, port, open_browser):
    """Simulate at real-time pace with the viewer following live, writing the same file as record.

    The viewer can be paused and scrubbed back while the match goes on. When the match is over
    the viewer stays up until Ctrl-C.
    """
    from robocon import spawn
    from robocon.viewer.server import start_live

    match = _load(programs, match_file, seed, duration, output, untrusted)
    with spawn.ctrl_c_to_the_main_thread():
        live = start_live(output, host, port, ready=_announce(open_browser, "robocon: viewer at {url}", err=True))
    status = 1
    try:
        status = _record(match, output, as_json, quiet, wall_limit, memory_limit, pace=speed, progress_bar=False)
        if status == 0:
            try:
                click.echo(f"robocon: match over; the viewer stays at {live.url} until Ctrl-C", err=True)
                live.wait()
            except KeyboardInterrupt:
                pass
    finally:
        live.close()
    sys.exit(status)


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.argument("other", required=False, type=click.Path(dir_okay=False))
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to listen on.")
@click.option("--port", default=8080, show_default=True, type=int, help="Port (0: any free port).")
@click.option("--open", "open_browser", is_flag=True, help="Open the viewer in the web browser.")
def replay(file, other, host, port, open_browser):
    """Play a match file in the browser: pause, scrub, speed, vision beams, consoles, scores.

    With a second file (OTHER, match b), both play on FILE's timeline: b's robots and tokens as
    ghosts over FILE's, both consoles and scores, and the first moment they part marked, with a
    button to jump there and a panel saying what differs.
    """
    from robocon.viewer.server import serve

    serve(file, host, port, ready=_announce(open_browser, "robocon: viewer at {url} (Ctrl-C to stop)"), other=other)


def _announce(open_browser: bool, text: str, err: bool = False):
    """The viewer's ready(url): print where it is, and open it in the browser if asked."""
    def ready(url):
        click.echo(text.format(url=url), err=err)
        if open_browser:
            import webbrowser

            if not webbrowser.open(url):
                click.echo(f"robocon: warning: no web browser could be opened; open {url} yourself", err=True)

    return ready


@cli.command()
@click.argument("folder", default=".", type=click.Path(file_okay=False))
def new(folder):
    """Start a team folder: the example robots and a match.toml that plays them.

    FOLDER (default: the current one) is created if need be; no file in it is overwritten.
    Then: cd FOLDER && robocon record --match match.toml && robocon replay match.mcap
    """
    from robocon import examples

    try:
        written = examples.copy_starter(Path(folder))
    except FileExistsError as exc:
        raise BadInput(f"{exc.filename}: already exists; robocon new does not overwrite files "
                       "(choose an empty folder)") from None
    except OSError as exc:
        raise BadInput(f"{exc.filename or folder}: cannot write: {exc.strerror or exc}") from None
    click.echo(f"robocon: wrote {', '.join(p.name for p in written)} into {folder}")
    go = "" if Path(folder).resolve() == Path.cwd().resolve() else f"cd {folder} && "
    click.echo(f"next: {go}robocon record --match match.toml && robocon replay match.mcap")


@cli.command()
@click.argument("a", type=click.Path(dir_okay=False))
@click.argument("b", type=click.Path(dir_okay=False))
def diff(a, b):
    """Print the first moment two matches part, and what differs there.

    They are compared by time, not by bytes: two attempts with different programs are the
    point. The state hashes say in which second the simulations part; the first differing pose,
    print, event, see() or score says when it shows. Exit status 0 if they play the same match,
    1 if they differ, 2 if a file cannot be read.
    """
    from robocon.formats.diff import divergence_report, first_divergence
    from robocon.formats.reader import read_match

    div = first_divergence(read_match(a), read_match(b))
    for line in divergence_report(div, (a, b)):
        click.echo(terminal_safe(line))
    sys.exit(0 if div.same else 1)


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.argument("other", required=False, type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Where to write the page (default: FILE with .html in place of its suffix; "
                   "with OTHER, FILE-vs-OTHER.html).")
def export(file, other, output):
    """Write a match file as one HTML page that plays it in any browser, offline.

    The page needs nothing else (no robocon, no Python, no network): send it to someone and they
    double-click it to watch the match, scrub it, read the consoles and the score. With a second
    file (OTHER, match b), the page plays both as `robocon replay FILE OTHER` does.
    """
    from robocon.viewer.export import default_output, export_file

    target = Path(output) if output else default_output(file, other)
    for source in (file, other):
        if source is not None and target.absolute() == Path(source).absolute():
            raise BadInput(f"{target}: is the match file itself; choose another name with -o")
    _check_writable(str(target), "the page")
    try:
        written = export_file(file, target, other)  # a MatchFileError is shown as replay shows it
    except OSError as exc:
        raise BadInput(f"{target}: cannot write the page: {exc.strerror or exc}") from None
    click.echo(f"{written}: {written.stat().st_size / 1e6:.1f} MB, opens in a browser without robocon")


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def info(file, as_json):
    """Summarise a match file: scores, breakdown and how each robot ended."""
    from robocon.formats.reader import read_match
    from robocon.formats.summary import summarize

    log = read_match(file)
    summary = summarize(log)
    if as_json:
        click.echo(json.dumps(summary))
        return
    click.echo(_headline(summary, file))
    abort = summary.get("abort")
    if isinstance(abort, dict) and abort.get("message"):
        click.echo(f"aborted: {terminal_safe(abort['message'])}")
    for note in log.notes:
        click.echo(f"note: {terminal_safe(note)}")
    click.echo(_score_table(summary))
    if summary["breakdown"]:
        click.echo("breakdown:")
        for item in summary["breakdown"]:
            what = f"token {item['code']}" if item["code"] is not None else "robot"
            team = "nobody" if item["team"] is None else f"team {item['team']}"
            click.echo(f"  {what:<10} {item['points']:+d} to {team} ({terminal_safe(item['for'])})")


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-y", "--yes", is_flag=True, expose_value=False, callback=lambda ctx, _, value: ctx.meta.update(yes=value),
              help="Run the file's programs without asking, though you did not record it.")
@click.option("--wall-limit", default=10.0, show_default=True, type=click.FloatRange(min=0.1),
              help="Seconds one robot turn may take (as for record).")
@click.option("--memory-limit", default=2048, show_default=True, type=click.IntRange(min=64),
              help="Megabytes the robots may allocate, an equal share each (as for record).")
def verify(file, wall_limit, memory_limit):
    """Re-simulate a match from its file's own inputs and compare it, record by record.

    Verifying runs the programs the file holds on this computer, like any script from whoever
    sent the file: for a file you did not record, verify says so and asks first (--yes: do not
    ask; with no terminal to ask on it refuses unless --yes). They run as `record` runs them, in
    the supervised simulation process with the same limits, and confined where the platform
    allows (Linux: no network nor local socket, no file outside their temporary folder written, nor
    read outside it and the Python installation). Exit status 0 if identical, 1 if not (naming the first
    divergent second and what differs), 2 for a bad file or no consent.
    """
    from robocon import consent
    from robocon.engine.confine import available
    from robocon.verify import programs_of, verify as verify_file

    if not consent.recorded_here(file):
        programs = programs_of(file)   # MatchFileError (one line) for a file that is none
        interactive = sys.stdin.isatty() and sys.stderr.isatty()
        consent.ask(terminal_safe(file), [terminal_safe(p) for p in programs], available(),
                    yes=click.get_current_context().meta.get("yes", False),
                    interactive=interactive,
                    confirm=lambda text: click.confirm(text, default=False, err=True))

    notes = []

    def on_note(line):  # printed at once: a re-simulation can take minutes
        notes.append(line)
        click.echo(terminal_safe(line))

    try:
        verdict = verify_file(file, wall_limit=wall_limit, memory_limit=memory_limit * 1024**2, on_note=on_note)
    except KeyboardInterrupt:
        click.echo("robocon: verify interrupted", err=True)
        sys.exit(130)
    lines = verdict.message.splitlines()
    for line in lines[len(notes):] if lines[:len(notes)] == notes else lines:
        click.echo(terminal_safe(line))
    for line in verdict.differences:
        click.echo(f"  {terminal_safe(line)}")
    sys.exit(0 if verdict.identical else 1)


def _batch_progress(total: int, out: _Output) -> tuple[BatchProgress, Callable]:
    """The batch's progress display, and its on_done(row, done, kept) for run_batch: a match that
    recorded nothing, was aborted or was cut short counts as failed."""
    progress = BatchProgress(total, colours(click.get_current_context().color, sys.stderr),
                             write=lambda text: out.echo(text, err=True, nl=False))
    failed = [0]

    def on_done(row: dict, done: int, kept: int) -> None:
        if row["status"] in ("failed", "aborted", "truncated"):
            failed[0] += 1
        progress.done(done, kept, failed[0])

    return progress, on_done


def _scheduler_pool(address: str):
    """A Dask pool on the cluster at `address`, or BadInput if it cannot be reached."""
    from robocon.cluster import ClusterUnavailable, DaskPool

    try:
        return DaskPool.connect(address)
    except ClusterUnavailable as exc:
        raise BadInput(str(exc)) from None


@cli.command()
@click.argument("programs", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--match", "match_path", type=click.Path(), help="A match file (TOML), or a folder of them.")
@click.option("--batch", "batch_file", type=click.Path(dir_okay=False),
              help="A batch file (TOML) with any of these options as keys; options given here win.")
@click.option("--seeds", help="Seeds: 0-99, 3,5,8 or 0-9,20-29 [default: the match's own seed].")
@click.option("--rotate", type=click.Choice(ROTATE_CHOICES), is_flag=False, flag_value="rotations",
              help="Move the robots round the zones: --rotate (the 4 rotations) or --rotate=all "
                   "(every assignment of the robots to zones).")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), help="Match length in seconds.")
@click.option("-o", "--output", help="The folder for the match files and the table, or an fsspec URL "
                                     "(s3://bucket/night) [default: batch].")
@click.option("-j", "--jobs", type=click.IntRange(min=1), help="Matches at once [default: the number of cores].")
@click.option("--scheduler", help="Run on the Dask cluster whose scheduler is at tcp://HOST:PORT "
                                  "(pip install 'robocon[cluster]').")
@click.option("--resume", is_flag=True, help="Keep the matches whose file is already finished from the same inputs.")
@click.option("--wall-limit", type=click.FloatRange(min=0.1),
              help="Seconds one robot turn may take, as for record [default: 10].")
@click.option("--memory-limit", type=click.IntRange(min=64),
              help="Megabytes the robots of each match may allocate, as for record [default: 2048].")
@click.option("--untrusted", is_flag=True, help="Every match as `record --untrusted` makes it.")
def batch(programs, match_path, batch_file, seeds, rotate, duration, output, jobs, scheduler, resume,
          wall_limit, memory_limit, untrusted):
    """Run many matches (seeds x line-ups) on all cores or a Dask cluster, with a results table.

    \b
    robocon batch mine.py rival.py --seeds 0-99 --rotate
    robocon batch --match league.toml --seeds 0-9 -o league --scheduler tcp://10.0.0.5:8786

    Every match file is what `robocon record` makes for the same inputs, supervised the same
    way (a crash or a hang ends that match alone). The folder gets one match file per match,
    results.csv and results.json; the end prints each program's scores, wins and crashes.
    """
    from robocon.batch import BatchSpec, load_bases, load_batch_file, parse_seeds, plan, run_batch
    from robocon.results import summary_text

    given = load_batch_file(batch_file) if batch_file else {}
    if batch_file and (programs or match_path) and ("programs" in given or "match" in given):
        raise BadInput("give the matches in the batch file or on the command line, not both")
    programs = programs or tuple(given.get("programs", ()))
    match_path = match_path or given.get("match")
    seed_list = parse_seeds(seeds) if seeds is not None else given.get("seeds")
    rotate = rotate or given.get("rotate", "none")
    duration = duration if duration is not None else given.get("duration")
    output = str(output or given.get("output", "batch"))
    jobs = jobs or given.get("jobs") or os.cpu_count() or 1
    scheduler = scheduler or given.get("scheduler")
    wall_limit = wall_limit or given.get("wall_limit", 10.0)
    memory_limit = (memory_limit or given.get("memory_limit", 2048)) * 1024**2

    bases = load_bases(programs, match_path, Path.cwd())
    untrusted = untrusted or given.get("untrusted", False)
    planned = plan(BatchSpec(bases, seed_list, rotate, duration, untrusted))
    remote, staging = None, None
    if "://" in output:
        import tempfile

        from robocon.batch import RemoteFolder

        remote = RemoteFolder(output)
        there = remote.holding([p.name for p in planned])
        staging = tempfile.mkdtemp(prefix="robocon-batch-")
        folder = Path(staging)
    else:
        folder = Path(output)
        if folder.exists() and not folder.is_dir():
            raise BadInput(f"{output}: cannot write the batch there: it is not a folder")
        there = [p.name for p in planned if (folder / p.name).exists()] if folder.is_dir() else []
    if there and not resume:
        more = f" (and {len(there) - 1} more)" if len(there) > 1 else ""
        raise BadInput(f"{output}: already holds {there[0]}{more}; --resume keeps the finished ones, "
                       "or choose another folder with -o")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"{output}: cannot make the folder: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise BadInput(f"{output}: cannot write the batch there: the folder is not writable")
    pool = _scheduler_pool(scheduler) if scheduler else None
    if remote is not None and resume:
        remote.fetch(there, folder)

    out = _Output()
    for match in bases:
        for note in match.warnings:
            out.echo(f"robocon: warning: {terminal_safe(note)}", err=True)
    where = f"the cluster at {scheduler}" if pool else f"{min(jobs, len(planned))} local workers"
    out.echo(f"robocon: {len(planned)} matches on {where}, into {output.rstrip('/')}/", err=True)
    signals = []
    progress, on_done = _batch_progress(len(planned), out)
    try:
        ran = run_batch(planned, folder, jobs=jobs, pool=pool, wall_limit=wall_limit, memory_limit=memory_limit,
                        resume=resume, on_done=on_done, on_running=progress.running, on_signal=signals.append,
                        on_file=remote.put if remote is not None else None)
    finally:
        progress.close()
        if pool is not None:
            pool.close()
        if staging is not None:
            import shutil

            shutil.rmtree(staging, ignore_errors=True)
    if ran.kept:
        out.echo(f"robocon: kept {ran.kept} finished matches from before (--resume)", err=True)
    out.echo(summary_text(ran.rows))
    table = output.rstrip("/")
    out.echo(f"{table}/results.csv, {table}/results.json: {len(ran.rows)} of {len(planned)} matches")
    if ran.interrupted:
        out.echo(f"robocon: interrupted: {len(ran.rows)} of {len(planned)} matches finished, in the table; "
                 "run the same command with --resume for the rest", err=True)
        sys.exit(SIGNAL_EXIT.get(signals[0], 130) if signals else 130)
    failed = [row for row in ran.rows if row["status"] == "failed"]
    for row in failed:
        out.echo(f"robocon: error: {row['name']}: {row['error']}", err=True)
    sys.exit(1 if failed else 0)


def main():
    """Console-script entry point (robocon.__main__ catches a Ctrl-C before this is imported).

    A Ctrl-C outside a recording (which handles its own) is one line and exit status 130."""
    try:
        cli.main(prog_name="robocon")  # it exits with the status (_Commands.main)
    except (click.Abort, KeyboardInterrupt):
        from robocon.__main__ import interrupted

        interrupted()
