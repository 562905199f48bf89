"""Example robot programs, shipped with robocon; the demo match runs four of them."""

from importlib import resources
from pathlib import Path


def path(name: str) -> Path:
    """The filesystem path of a bundled example file."""
    return Path(str(resources.files(__name__).joinpath(name)))
