"""The byte-identity oracle: ten seconds of the demo match hash to a digest pinned here.

A refactor must keep these bytes. A change that alters the match file ON PURPOSE updates the
digest in the same commit and says why in its message (see git log -p tests/test_digest.py).

The bytes also depend on the versions of Python, pymunk and numpy (physics and maths may round
differently) and fissix (whose version the inputs record, as it translates Python 2 programs),
which every match file records in its inputs; the digest is keyed by them, and on other versions
the test is skipped, naming the versions it saw.
"""

import hashlib

import pytest

from click.testing import CliRunner

from robocon.cli import cli
from robocon.formats.reader import read_match

# (python, pymunk, numpy, fissix) -> SHA-256 of the first 10 s of examples/demo.toml.
DEMO_10S = {
    ("3.11.7", "7.4.0", "2.4.6", "24.4.24"): "da60be90357124ba7054c376c35ace1a5aadb56e6948cf342bee3ede825d724e",
}


def test_demo_bytes_are_pinned(tmp_path):
    # The user's path: `robocon record` with no programs records the demo (in a child process).
    path = tmp_path / "demo.mcap"
    result = CliRunner().invoke(cli, ["record", "--duration", "10", "--quiet", "-o", str(path)],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    runtime = read_match(path).inputs["runtime"]
    key = (runtime["python"], runtime["pymunk"], runtime["numpy"], runtime.get("fissix"))
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if key not in DEMO_10S:
        pytest.skip(f"no pinned demo digest for python {key[0]}, pymunk {key[1]}, numpy {key[2]}, fissix {key[3]} "
                    f"(this run gives {digest}); pinned: {sorted(DEMO_10S)}")
    assert digest == DEMO_10S[key], (
        "the demo's match file changed: if on purpose, update DEMO_10S and say why in the commit")
