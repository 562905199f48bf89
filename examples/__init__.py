"""Example robot programs, shipped with robocon: the demo match (demo.toml) runs prospector.py in
all four zones; square.py (with drive.py) is the smallest program that moves. `robocon new`
copies the programs and match.toml, a match of two of them, into a team's folder."""

from importlib import resources
from pathlib import Path

STARTER_MATCH = "match.toml"


def path(name: str) -> Path:
    """The filesystem path of a bundled example file."""
    return Path(str(resources.files(__name__).joinpath(name)))


def starter_files() -> list[str]:
    """The files `robocon new` copies: every example program and the starter match."""
    programs = sorted(entry.name for entry in resources.files(__name__).iterdir()
                      if entry.name.endswith(".py") and not entry.name.startswith("_"))
    return [*programs, STARTER_MATCH]


def copy_starter(folder: Path) -> list[Path]:
    """Copy starter_files() into `folder` (made if need be) and return the paths written.
    Raises FileExistsError, naming the file, before writing anything if one is already there."""
    names = starter_files()
    targets = [folder / name for name in names]
    for target in targets:
        if target.exists():
            raise FileExistsError(17, "File exists", str(target))
    folder.mkdir(parents=True, exist_ok=True)
    for name, target in zip(names, targets):
        with open(target, "xb") as out:  # "x": never replace a file made meanwhile
            out.write(resources.files(__name__).joinpath(name).read_bytes())
    return targets
