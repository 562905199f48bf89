"""`python -m robocon` and the `robocon` command.

A Ctrl-C at any moment, even while the command line is still loading, is one line and exit
status 130, never a traceback. From this file's first lines until the command line is loaded
a Ctrl-C ends the process at once with that line; while a command runs it is a
KeyboardInterrupt, which the command handles (a recording finishes its file); once the command
is done it is ignored (the command's status stands). Before Python runs this file (its own
start-up: site, finding robocon) only Python's default applies: the process ends by SIGINT,
which a shell reports as status 130, or Python prints its own traceback from its start-up.
"""

import _signal   # built in: installing the handler below costs no import
import os
import sys


def interrupted():
    """Say so and exit 130 now. (os._exit: an interrupt that arrived in some code the interpreter
    runs for an import would otherwise turn exit status 130 into death by SIGINT.)"""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        os.write(2, b"robocon: interrupted\n")
    except OSError:
        pass
    os._exit(130)


def _at_once(signum, frame):
    interrupted()


def _ctrl_c_ends_at_once():
    """Ctrl-C is `interrupted()` at once, with no KeyboardInterrupt that some code (an import,
    the interpreter's shutdown) could print as a traceback."""
    _signal.signal(_signal.SIGINT, _at_once)


if __name__ == "__main__":   # `python -m robocon`: before anything else is imported
    _ctrl_c_ends_at_once()


def _threads_that_never_take_ctrl_c():
    """Import numpy with the terminal's signals blocked, so that the threads its BLAS library
    starts at import inherit them blocked and a Ctrl-C always comes to the main thread
    (robocon.spawn.ctrl_c_to_the_main_thread says why)."""
    from robocon.spawn import ctrl_c_to_the_main_thread

    with ctrl_c_to_the_main_thread():
        try:
            import numpy  # noqa: F401
        except ImportError:
            pass


def main():
    _ctrl_c_ends_at_once()   # the `robocon` command's script comes here first
    try:
        _threads_that_never_take_ctrl_c()
        from robocon.cli import main as cli_main
        # From here a Ctrl-C is a KeyboardInterrupt, which the commands handle (robocon.cli).
        _signal.signal(_signal.SIGINT, _signal.default_int_handler)
        cli_main()
    except KeyboardInterrupt:
        interrupted()
    finally:
        # The command is done and its exit status on its way out: a Ctrl-C now changes nothing
        # (ignored, rather than handled: Python keeps an ignored signal ignored to its very end).
        _signal.signal(_signal.SIGINT, _signal.SIG_IGN)


if __name__ == "__main__":
    main()
