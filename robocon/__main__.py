"""`python -m robocon` and the `robocon` command.

A Ctrl-C at any moment, even while the command line is still loading, is one line and exit
status 130, never a traceback.
"""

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


def main():
    try:
        from robocon.cli import main as cli_main
    except KeyboardInterrupt:
        interrupted()
    cli_main()


if __name__ == "__main__":
    main()
