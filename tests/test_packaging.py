"""The package's metadata (issue 11, item 5): an SPDX licence with its file, PyPI's own
classifiers, one source for the version, and a lower bound on every dependency that .ci/run
installs and tests (.ci/lowest_versions.py)."""

from __future__ import annotations

import importlib.metadata
import sys
import tomllib
from pathlib import Path

import pytest

import robocon

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PROJECT = PYPROJECT["project"]
sys.path.insert(0, str(ROOT / ".ci"))
import lowest_versions  # noqa: E402


def test_licence_is_an_spdx_expression_with_its_files():
    assert PROJECT["license"] == "MIT"  # a string: the table form is deprecated by setuptools
    assert PROJECT["license-files"] == ["LICENSE", "formats/foxglove_schemas/LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n\nCopyright (c) 2026 The robocon authors")
    assert not any(c.startswith("License ::") for c in PROJECT["classifiers"])  # the expression says it
    build = PYPROJECT["build-system"]["requires"]
    assert "setuptools>=77" in build  # the first to read `license` as an SPDX expression


def test_classifiers_are_pypis_and_say_platforms_pythons_and_audience():
    from trove_classifiers import classifiers

    ours = PROJECT["classifiers"]
    assert set(ours) <= classifiers, sorted(set(ours) - classifiers)
    # the platforms the README's "Where it runs" names
    assert {c for c in ours if c.startswith("Operating System ::")} == {
        "Operating System :: POSIX :: Linux", "Operating System :: MacOS", "Operating System :: Microsoft :: Windows"}
    readme = (ROOT / "README.md").read_text()
    assert "## Where it runs\n\nLinux, macOS and Windows, Python 3.11 or newer." in readme
    assert "Programming Language :: Python :: 3.11" in ours and "Intended Audience :: Education" in ours
    low = PROJECT["requires-python"]
    assert low == ">=3.11"
    assert "Programming Language :: Python :: 3.10" not in ours


def test_the_version_is_written_once():
    assert "version" not in PROJECT and PROJECT["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "robocon.__version__"}
    assert importlib.metadata.version("robocon") == robocon.__version__  # the installed metadata agrees
    written = f'"{robocon.__version__}"'
    hits = [str(path.relative_to(ROOT)) for path in sorted(ROOT.rglob("*"))
            if path.suffix in (".py", ".toml", ".cfg") and path.is_file()
            and not {"tests", "build", "node_modules", ".git"} & set(path.relative_to(ROOT).parts)
            and written in path.read_text(errors="replace")]
    assert hits == ["robocon/__init__.py"]


def test_every_dependency_has_a_lower_bound_that_ci_installs():
    requirements = PROJECT["dependencies"] + [r for extra in PROJECT["optional-dependencies"].values() for r in extra]
    pins = lowest_versions.lowest(requirements)
    assert [p.split("==")[0] for p in pins] == [r.split(">")[0].split("[")[0].strip() for r in requirements]
    assert "mcap==1.5" in pins  # Writer.flush(), which the crash-safe writer calls, is new in mcap 1.5
    with pytest.raises(ValueError, match="lower bound"):
        lowest_versions.lowest(["numpy<3"])
    with pytest.raises(ValueError, match="lower bound"):
        lowest_versions.lowest(["numpy"])
    run = (ROOT / ".ci" / "run").read_text()
    assert 'python .ci/lowest_versions.py > "$lowest/constraints.txt"' in run  # CI installs them...
    assert 'pip install --quiet -c "$lowest/constraints.txt" -e ".[test]"' in run
    assert run.rstrip().endswith('pytest -q -m "not heavy"')  # ...and runs the tests there, less the heavy ones
