"""The translation cache of Python 2 programs (engine/python2_cache.py): a program is translated
once, a cached translation is exactly a fresh one, and nothing about the cache (a read-only home,
a damaged entry, a folder others may write to) stops a program loading or changes a match."""

import ast
import json
import os
import subprocess
import sys

import pytest

from robocon.engine import python2, python2_cache
from robocon.engine.python2_cache import TranslationCache

from conftest import prints

# `except E, e` and a tuple parameter make fissix add lines: the line map is not the identity.
PROGRAM = """\
import sys
def half((a, b)):
    return a / 2, b <> 0
try:
    int("x")
except ValueError, e:
    print >>sys.stderr, "caught", e
print half((7, 0)), 0777, 10L, `3`
"""


def _dump(module):
    return ast.dump(module, include_attributes=True)


def test_a_cached_translation_is_the_fresh_one(tmp_path):
    cache = TranslationCache(tmp_path)
    fresh, features = python2.translate(PROGRAM, "p.py", python2_cache.NONE)
    assert list(tmp_path.iterdir()) == []
    first, _ = python2.translate(PROGRAM, "p.py", cache)                 # a miss: translated, kept
    (entry,) = tmp_path.glob("*.json")
    assert entry.name == TranslationCache.key(PROGRAM) + ".json"
    again, again_features = python2.translate(PROGRAM, "p.py", cache)    # a hit
    assert _dump(first) == _dump(again) == _dump(fresh) and again_features == features
    held = json.loads(entry.read_text())
    assert held["lines"] is not None                     # the moved lines' map is kept with the text
    assert "!=" in held["text"] and "0o777" in held["text"] and "<>" not in held["text"]


def test_the_key_is_the_source_and_what_translates_it():
    assert TranslationCache.key(PROGRAM) == TranslationCache.key(PROGRAM)
    assert TranslationCache.key(PROGRAM) != TranslationCache.key(PROGRAM + "\n")
    assert len(TranslationCache.key("")) == 64


@pytest.mark.parametrize("damage", ["", "{", '{"text": 3, "lines": null, "features": []}',
                                    '{"text": "x = 1\\n", "lines": [0, 1], "features": []}',
                                    '{"text": "x = 1\\n", "lines": [0, 1, 1, 1], "features": []}',
                                    '{"text": "x = 1\\n", "lines": null, "features": [1]}', "[]"])
def test_a_damaged_entry_is_a_miss_and_is_replaced(tmp_path, damage):
    cache = TranslationCache(tmp_path)
    (tmp_path / (cache.key(PROGRAM) + ".json")).write_text(damage)
    assert cache.get(PROGRAM) is None
    module, _ = python2.translate(PROGRAM, "p.py", cache)
    assert _dump(module) == _dump(python2.translate(PROGRAM, "p.py", python2_cache.NONE)[0])
    assert cache.get(PROGRAM) is not None


def test_an_error_is_never_kept(tmp_path):
    cache = TranslationCache(tmp_path)
    for _ in range(2):
        with pytest.raises(python2.Python2Error, match="bad.py:1"):
            python2.translate("print 'a' 'b\n", "bad.py", cache)
    assert list(tmp_path.iterdir()) == []


def test_the_oldest_entries_go_beyond_the_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(python2_cache, "MAX_ENTRIES", 4)
    cache = TranslationCache(tmp_path)
    for n in range(4):
        source = f"print {n}\n"
        python2.translate(source, "p.py", cache)
        os.utime(tmp_path / (cache.key(source) + ".json"), (1000 + n, 1000 + n))
    assert len(list(tmp_path.glob("*.json"))) == 4
    python2.translate("print 4\n", "p.py", cache)      # the fifth: down to half the limit, the newest
    kept = {p.name for p in tmp_path.glob("*.json")}
    assert kept == {cache.key(f"print {n}\n") + ".json" for n in (3, 4)}


def test_only_a_private_folder_is_used(tmp_path):
    own = tmp_path / "own" / "robocon"
    assert python2_cache._private_folder(own) and oct(own.stat().st_mode & 0o777) == "0o700"
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o777)
    shared.chmod(0o777)                      # others may write here: never trusted
    assert not python2_cache._private_folder(shared)
    (tmp_path / "link").symlink_to(own)
    assert not python2_cache._private_folder(tmp_path / "link")
    (tmp_path / "file").write_text("")
    assert not python2_cache._private_folder(tmp_path / "file" / "robocon")


def _in_a_process(code: str, **env) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if k not in ("ROBOCON_CACHE_DIR", "XDG_CACHE_HOME", "TMPDIR")}
    return subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                          env={**base, **env}, timeout=120)


TRANSLATE = ("import sys\nfrom robocon.engine import python2, python2_cache\n"
             "print(python2.translated_source('print 7/2\\n'))\n"
             "print(python2_cache.default().folder)\nprint('fissix' in sys.modules)\n")


def test_a_read_only_home_still_translates(tmp_path):
    # HOME a plain file: nothing can be made under it (not even by root). Neither in TMPDIR.
    (tmp_path / "home").write_text("")
    (tmp_path / "tmp").write_text("")
    done = _in_a_process(TRANSLATE, HOME=str(tmp_path / "home"), TMPDIR=str(tmp_path / "tmp"))
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["__py2_print__(None, False, __py2_div__(7, 2))", "None", "True"]
    # With the home read-only but a temporary folder to write to, the cache lives there.
    (tmp_path / "tmp2").mkdir()
    done = _in_a_process(TRANSLATE, HOME=str(tmp_path / "home"), TMPDIR=str(tmp_path / "tmp2"))
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[1] == str(tmp_path / "tmp2" / f"robocon-{os.getuid()}" / "python2")
    assert list((tmp_path / "tmp2" / f"robocon-{os.getuid()}").glob("fissix-*/Grammar*.pickle"))


def test_a_cached_translation_needs_no_fissix(tmp_path):
    folder = tmp_path / "cache"
    done = _in_a_process(TRANSLATE, ROBOCON_CACHE_DIR=str(folder))
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[1:] == [str(folder / "python2"), "True"]
    # The second process finds it: fissix is not even imported.
    again = _in_a_process(TRANSLATE, ROBOCON_CACHE_DIR=str(folder))
    assert again.returncode == 0, again.stderr
    assert again.stdout.splitlines() == [lines[0], str(folder / "python2"), "False"]
    # An empty ROBOCON_CACHE_DIR: no cache.
    off = _in_a_process(TRANSLATE, ROBOCON_CACHE_DIR="")
    assert off.returncode == 0, off.stderr
    assert off.stdout.splitlines() == [lines[0], "None", "True"]


def test_a_match_is_the_same_with_and_without_the_cache(simulate, tmp_path, monkeypatch):
    programs = {"main.py": PROGRAM + "import helper\nprint helper.f(9)\n"}
    helper = {"helper.py": "def f(n):\n    if n <> 0:\n        return n / 2\n"}
    monkeypatch.setattr(python2_cache, "default", lambda: python2_cache.NONE)
    log, plain = simulate(programs, files=helper, duration=1)
    (tmp_path / "cache").mkdir()
    cache = TranslationCache(tmp_path / "cache")
    monkeypatch.setattr(python2_cache, "default", lambda: cache)
    _, missed = simulate(programs, files=helper, duration=1)
    assert len(list((tmp_path / "cache").glob("*.json"))) == 2      # the program and its helper
    _, hit = simulate(programs, files=helper, duration=1)
    assert prints(log, 0) == ["(3, False) 511 10 3", "4"]
    assert plain.path.read_bytes() == missed.path.read_bytes() == hit.path.read_bytes()
