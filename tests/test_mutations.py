"""The mutation check (tests/mutations.py) stays runnable: each mutation's text is still in its
file exactly once. When code moves, this fails here, in every run, instead of the check
reporting "NOT APPLIED" the next time someone runs it by hand."""

from mutations import MUTATIONS, ROOT


def test_every_mutation_still_applies_to_the_code():
    found = {m.name: (ROOT / m.path).read_text(encoding="utf-8").count(m.old) for m in MUTATIONS}
    assert found == {m.name: 1 for m in MUTATIONS}
    assert all((ROOT / test.split("::")[0]).is_file() for m in MUTATIONS for test in m.tests)
