"""The user's path: build a wheel, install it in a fresh venv, use it from another folder."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(ROOT)],
                   check=True, timeout=600)
    (wheel,) = (tmp / "dist").glob("robocon-*.whl")
    # The venv gets no pip of its own: this pip installs into it (--python). --no-compile: Python
    # compiles what a command imports as it runs; compiling all of numpy, viser and the rest up
    # front would be most of the install's time.
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(tmp / "venv")], check=True, timeout=600)
    python = tmp / "venv" / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-compile", str(wheel)],
                   check=True, timeout=900)
    return tmp, wheel, tmp / "venv" / "bin"


def test_wheel_contents(venv):
    import zipfile

    _, wheel, _ = venv
    names = zipfile.ZipFile(wheel).namelist()
    assert "robocon/configs/goldrush.toml" in names and "robocon/configs/minibot.toml" in names
    assert "robocon/examples/demo.toml" in names and "robocon/examples/prospector.py" in names
    assert "robocon/robot/__init__.py" in names and "robocon/engine/match.py" in names
    assert {"robocon/viewer/page/page.html", "robocon/viewer/page/player.js"} <= set(names)
    assert {"robocon/formats/foxglove_schemas/SceneUpdate.json", "robocon/formats/foxglove_schemas/LICENSE",
            "robocon/formats/foxglove-layout.json"} <= set(names)
    tops = {name.split("/")[0] for name in names}
    assert tops <= {"robocon"} | {n for n in tops if n.endswith(".dist-info")}
    # the metadata: one version (robocon.__version__), the SPDX licence with both licence files
    import robocon

    (metadata,) = [n for n in names if n.endswith(".dist-info/METADATA")]
    lines = zipfile.ZipFile(wheel).read(metadata).decode().split("\n\n")[0].splitlines()
    assert f"Version: {robocon.__version__}" in lines and "License-Expression: MIT" in lines
    assert {"License-File: LICENSE", "License-File: formats/foxglove_schemas/LICENSE"} <= set(lines)
    assert {"Classifier: Operating System :: POSIX :: Linux", "Classifier: Operating System :: MacOS"} <= set(lines)
    assert {n.split(".dist-info/")[1] for n in names if "/licenses/" in n} == {
        "licenses/LICENSE", "licenses/formats/foxglove_schemas/LICENSE"}


def test_installed_cli_from_another_folder(venv, tmp_path):
    _, _, bin_dir = venv
    # A student's folder full of names that must not shadow the simulator.
    for name in ("robot.py", "engine.py", "formats.py", "viewer.py", "robocon.py"):
        (tmp_path / name).write_text("raise SystemExit('shadowed: ' + __name__)\n")
    (tmp_path / "bot.py").write_text("import robot\nR = robot.Robot()\nR.motors[1] = R.motors[2] = 80\nprint('ok')\n")
    robocon = str(bin_dir / "robocon")
    done = subprocess.run([robocon, "record", "bot.py", "--duration", "5", "--json"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["robots"][0]["status"] == "finished"
    assert "[0   0.000] ok" in done.stderr
    info = subprocess.run([robocon, "info", "match.mcap", "--json"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert json.loads(info.stdout) == summary
    demo = subprocess.run([robocon, "record", "-q", "--duration", "10", "-o", "demo.mcap"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert demo.returncode == 0, demo.stderr
    page = subprocess.run([robocon, "export", "demo.mcap"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert page.returncode == 0, page.stderr
    assert "window.robocon" in (tmp_path / "demo.html").read_text()
    # No top-level `robot` package is installed (Robot Framework owns that name).
    probe = subprocess.run([str(bin_dir / "python"), "-c", "import robot"], cwd="/", capture_output=True, text=True)
    assert "ModuleNotFoundError" in probe.stderr
