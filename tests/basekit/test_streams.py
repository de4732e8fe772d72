"""The named random streams: one table, no two uses on one stream, no stream key written as a bare number."""

import ast

import pytest

from basekit import streams
from tests.support import ROOT

ENTROPY_WORDS = ("MAP_DRAW", "UNIFORMS", "CONTROLLER", "KIDNAP", "FLEET_WORLD")
ROOT_SLOTS = ("REGROWTH_KEY", "MOVERS_KEY", "ARRANGEMENT_KEY", "TEAM_KEY")


def test_streams_that_can_meet_have_different_keys():
    words = [getattr(streams, n) for n in ENTROPY_WORDS]
    assert len(set(words)) == len(words)
    slots = [getattr(streams, n) for n in ROOT_SLOTS]
    assert len(set(slots)) == len(slots)
    # A fleet's robot i > 0 is seeded from [seed, i]: every entropy word must stay above the robot indices.
    from basekit.team import MAX_ROBOTS

    assert min(words) > MAX_ROBOTS


def _literal_stream_keys(tree: ast.AST) -> list[int]:
    """Line numbers of ``SeedSequence([...])`` calls or ``spawn_key=(...)`` tuples holding a bare integer."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
        if name != "SeedSequence":
            continue
        parts = [a for a in node.args if isinstance(a, (ast.List, ast.Tuple))]
        parts += [k.value for k in node.keywords if k.arg == "spawn_key" and isinstance(k.value, (ast.List, ast.Tuple))]
        if any(isinstance(e, ast.Constant) and isinstance(e.value, int) for p in parts for e in p.elts):
            found.append(node.lineno)
    return found


def test_the_scanner_finds_a_bare_stream_key():
    assert _literal_stream_keys(ast.parse("np.random.SeedSequence([seed, 0xC7, i])")) == [1]
    assert _literal_stream_keys(ast.parse("SeedSequence(s, spawn_key=(3, e))")) == [1]
    assert _literal_stream_keys(ast.parse("SeedSequence([seed, streams.KIDNAP])")) == []


@pytest.mark.parametrize("pkg", ["basekit", "neuromod", "robotsim", "discretizer"])
def test_no_module_writes_a_stream_key_as_a_number(pkg):
    # The benches draw their own throwaway streams; everything that makes a result takes its key from the table.
    bad = [f"{path.relative_to(ROOT)}:{line}" for path in sorted((ROOT / pkg).rglob("*.py"))
           if not path.name.startswith("bench_")
           for line in _literal_stream_keys(ast.parse(path.read_text(encoding="utf-8")))]
    assert bad == []
