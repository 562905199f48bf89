"""The layout speaks for itself: each package says what is in it and what it may import, and
the imports keep to it (data flows one way: configs -> engine -> match file -> viewer)."""

import ast
from pathlib import Path

import pytest

import robocon

ROOT = Path(robocon.__file__).resolve().parent.parent
PACKAGES = ("engine", "formats", "viewer", "robot", "robocon", "configs", "examples")

# What each package may import of the others ("version": robocon.__version__ from the top package).
ALLOWED = {
    "formats": set(),                              # the vocabulary: nothing of the others
    "robot": {"formats"},                          # nothing of the engine: robot/context.py is the contract
    "engine": {"formats", "robot", "version"},     # installs the robot module, implements its contract
    "viewer": {"formats", "version"},              # reads match files; never simulates
}


def _imports(path: Path, package: str):
    """(line, robocon package) of every robocon import in a file, at any depth of the code."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: within its own package
                continue
            base = node.module or ""
            names = [f"{base}.{alias.name}" if base == "robocon" else base for alias in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] != "robocon":
                continue
            if len(parts) == 1 or parts[1] not in PACKAGES + ("cli", "supervisor"):
                yield node.lineno, "version"
            else:
                yield node.lineno, parts[1]


def _violations(package: str):
    for path in sorted((ROOT / package).rglob("*.py")):
        for line, target in _imports(path, package):
            if target != package and target not in ALLOWED[package]:
                yield f"{path.relative_to(ROOT)}:{line} imports robocon.{target}"


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_keep_to_the_layout(package):
    assert list(_violations(package)) == []


def test_the_rules_would_catch_a_stray_import(tmp_path, monkeypatch):
    stray = tmp_path / "viewer" / "stray.py"
    stray.parent.mkdir()
    stray.write_text("def f():\n    from robocon.engine import match\n    return match\n")
    monkeypatch.setattr(f"{__name__}.ROOT", tmp_path)
    assert list(_violations("viewer")) == ["viewer/stray.py:2 imports robocon.engine"]


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_each_package_says_what_it_holds_and_may_import(package):
    doc = ast.get_docstring(ast.parse((ROOT / package / "__init__.py").read_text())) or ""
    modules = sorted(p.stem for p in (ROOT / package).glob("*.py") if p.stem != "__init__")
    missing = [m for m in modules if m not in doc]
    assert not missing, f"{package}/__init__.py does not say what {missing} hold"
    assert "import" in doc, f"{package}/__init__.py does not say what it may import"
