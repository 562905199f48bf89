"""The built-in configs (TOML), shipped as package data."""

from importlib import resources
from pathlib import Path


def path(name: str) -> Path:
    """The filesystem path of a built-in config file, e.g. path("goldrush.toml")."""
    return Path(str(resources.files(__name__).joinpath(name)))
