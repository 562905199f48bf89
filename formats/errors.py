"""The one base of robocon's own errors: a one-line message for the user and the exit status the
command line gives it (SPEC 8: 2 for bad usage or bad input, 1 for any other failure).

ConfigError (a bad config), MatchFileError (a file that is not a readable match file),
ViewerError (the viewer cannot start) and RecordingFailed (nothing could be recorded) derive
from it; `robocon` catches RoboconError once and exits with its status.
"""

from __future__ import annotations


class RoboconError(Exception):
    """An error the user can act on; str() is one line naming what is wrong and where."""

    exit_status = 2
