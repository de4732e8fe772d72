"""A seeded sample of the hostile corpus (tools/hostile_corpus.py, issue 22): two cases of every class.

Each case hands an entry point (a command line, or a loader) what a hostile or careless user would: it must
refuse with one line ``error: ...`` naming the file and field (or the flag), exit 2, no traceback, nothing
written and no folder left, or, for a case that may be valid, run; and nothing may hang. The whole corpus
(its count and pass count in docs/LIMITS.md) is ``python tools/hostile_corpus.py``. Here the refusals are not
timed (the suite has no timed tests): the corpus's own run checks that they come within 2 s.
"""

import importlib.util
import signal
import sys

import pytest
from tests.support import ROOT



@pytest.fixture(scope="module")
def corpus():
    spec = importlib.util.spec_from_file_location("hostile_corpus", ROOT / "tools" / "hostile_corpus.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["hostile_corpus"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_corpus_covers_every_class_of_the_issue(corpus):
    cases = corpus.build_cases()
    classes = {c.cls for c in cases}
    for cls in ("simulator hangs", "unstable physics", "robot config numbers", "sensor-log meta", "npz archives",
                "checkpoint fields", "start poses", "displaced names", "rooms with no room",
                "a refusal leaves a folder", "--scheduler", "slow refusals", "silent typos", "signals",
                "study flags", "study --resume folder", "transfer presets", "ROS 2 bags"):
        assert cls in classes
    assert len(cases) >= 1290  # at least the issue's own corpus
    assert len({c.label for c in cases}) == len(cases)  # every case named once
    # The same seed picks the same sample.
    assert [c.label for c in corpus.per_class(cases, 2)] == [c.label for c in corpus.per_class(cases, 2)]


def test_the_corpus_covers_every_command_line(corpus):
    """Every subcommand of the three programs (and the bag flags, whose files are read by other code) has cases."""
    import argparse

    import discretizer.app.cli
    import neuromod.cli
    import robotsim.cli

    entries = {" ".join(c.entry.split()[:2]) for c in corpus.build_cases()}
    labels = {c.entry for c in corpus.build_cases()}
    for module in (neuromod.cli, robotsim.cli, discretizer.app.cli):
        parser = module.build_parser()
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        for name in sub.choices:
            assert f"{parser.prog} {name}" in entries, f"{parser.prog} {name}"
    assert {"discretizer replay --bag", "discretizer transfer --record-bag"} <= labels


@pytest.mark.slow
def test_a_seeded_sample_of_every_class_refuses_cleanly(corpus):
    cases = corpus.build_cases()
    quiet = [c for c in cases if c.signal_at is None]
    sample = corpus.per_class(quiet, 2, seed=22)
    # One signal case, during the imports (the slower signal cases are tests/test_interrupts.py's and the corpus's).
    sample += [c for c in cases if c.signal_at == (signal.SIGINT, -1.0) and c.prog == "robotsim"]
    results = corpus.run_corpus(sample, progress=False, time_limit=float("inf"))
    failed = [f"{r.case.label}: {r.why} ({r.err[:200]})" for r in results if not r.ok]
    assert not failed, "\n".join(failed)
    assert len(results) == len(sample) and len({r.case.cls for r in results}) == len({c.cls for c in cases})
