"""Print pip constraints pinning every direct dependency of robocon (and of its test extra) to
the lowest version pyproject.toml allows: `python .ci/lowest_versions.py > lowest.txt`, then
`pip install -c lowest.txt -e ".[test]"`. .ci/run does that in a second virtual environment and
runs the tests there, so every lower bound is one the tests pass with.

A dependency without a lower bound (`>=`) is an error: its lowest allowed version is whatever
ancient release pip might find.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"
_REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(\[[^\]]*\])?\s*([^;]*)(;.*)?$")


def lowest(requirements: list[str]) -> list[str]:
    """`name==lower` for each requirement string ("name>=lower,<upper"); ValueError if one has no
    lower bound."""
    pins = []
    for text in requirements:
        found = _REQUIREMENT.match(text)
        if not found:
            raise ValueError(f"{text!r}: not a requirement this script understands")
        name, _, spec, _ = found.groups()
        bounds = [part.strip() for part in spec.split(",") if part.strip()]
        lower = [b[2:].strip() for b in bounds if b.startswith(">=")]
        if len(lower) != 1:
            raise ValueError(f"{text!r}: needs exactly one lower bound (>=)")
        pins.append(f"{name}=={lower[0]}")
    return pins


def main() -> int:
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    requirements = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        requirements += extra
    try:
        print("\n".join(lowest(requirements)))
    except ValueError as exc:
        print(f"lowest_versions.py: pyproject.toml: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
