"""Example robot programs, shipped with robocon: the demo match (demo.toml) runs prospector.py in
all four zones; square.py (with drive.py) is the smallest program that moves."""

from importlib import resources
from pathlib import Path


def path(name: str) -> Path:
    """The filesystem path of a bundled example file."""
    return Path(str(resources.files(__name__).joinpath(name)))
