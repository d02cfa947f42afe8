"""Fuzzing the loader with mutated real mission files.

Every mutant either loads (and then also formats, re-loads and runs a few ticks) or is rejected
with an InputError whose every diagnostic names the file and a line — never another exception.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from bt_scripted import TEST_REGISTRY
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from icedock.config import InputError
from icedock.missions import load
from icedock.missions.canonical import dump
from icedock.missions.executive import Executive

ROOT = Path(__file__).parent.parent
SEEDS = [p.read_text() for p in sorted((ROOT / "missions").rglob("*.yaml"))] + [
    p.read_text() for p in sorted((ROOT / "tests" / "conformance").glob("[!e]*.yaml"))
]
# replacement values: other node types and typos, wrong types, out-of-range numbers, references
VALUES = [
    "Sequence",
    "Fallback",
    "Inverter",
    "SubTree",
    "Sleep",
    "Parallel",
    "Switch2",
    "Sequense",
    "Main",
    "Dock",
    "id",
    "child",
    "children",
    "name",
    "msec",
    "num_attempts",
    "main",
    "trees",
    "include",
    "_autoremap",
    "-1",
    "0",
    "3",
    "1e309",
    ".nan",
    "-.inf",
    "2.5",
    "true",
    "null",
    "''",
    "'{x}'",
    "{x}",
    "'{bad key}'",
    "'{@root}'",
    "[1, 2]",
    "[]",
    "{}",
    "{a: b}",
    "SKIPPED",
    "RUNNING",
    "~",
    "0x1F",
    "2001-12-14",
]
# and YAML oddities: aliases, tags, complex keys, stray indicators
ODDITIES = [
    "&a [*a]",
    "*a",
    "!!binary aGk=",
    "!!set {a}",
    "? [k]",
    "- x",
    ":",
    "{",
    "[",
    "'",
    '"',
    "#",
    "|",
    ">",
    "%YAML 1.1",
    "\t",
]
STRUCTURAL = ("delete", "duplicate", "swap", "indent", "dedent", "insert")


def mutate(text: str, ops) -> str:
    lines = text.splitlines() or [""]
    for op, a, b, token in ops:
        i, j = a % len(lines), b % len(lines)
        line = lines[i]
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(j, line)
        elif op == "swap":
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "replace":  # a name or number of the line becomes the token
            words = re.findall(r"[\w.@+-]+", line)
            if words:
                lines[i] = line.replace(words[b % len(words)], token, 1)
        elif op == "indent":
            lines[i] = "  " + line
        elif op == "dedent":
            lines[i] = line[2:] if line.startswith("  ") else line
        elif op == "insert":
            pos = b % (len(line) + 1)
            lines[i] = line[:pos] + token + line[pos:]
    return "\n".join(lines) + "\n"


def mutations(most: int):
    where = (st.integers(0, 999), st.integers(0, 999))
    replace = st.tuples(st.just("replace"), *where, st.sampled_from(VALUES))
    other = st.tuples(st.sampled_from(STRUCTURAL), *where, st.sampled_from(VALUES + ODDITIES))
    # value changes keep the YAML readable, so most mutants reach the validator and executive
    return st.lists(st.one_of(replace, replace, other), min_size=1, max_size=most)


def check(path: Path, text: str) -> None:
    path.write_text(text)
    try:
        mission = load(path, TEST_REGISTRY)
    except InputError as exc:
        assert exc.diagnostics
        for d in exc.diagnostics:
            assert d.file == str(path) and d.line >= 1 and d.column >= 1 and d.message
        return
    canonical = path.with_suffix(".canonical.yaml")
    canonical.write_text(dump(mission, TEST_REGISTRY))
    load(canonical, TEST_REGISTRY)
    try:
        with Executive(mission, registry=TEST_REGISTRY, trace=[]) as ex:
            ex.run(0.1, 20)
    except InputError as exc:  # read before write, a tree that never yields: still located
        assert all(d.line >= 1 for d in exc.diagnostics)


FUZZ = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


@settings(max_examples=3000, **FUZZ)
@given(seed=st.sampled_from(SEEDS), ops=mutations(4))
def test_mutated_missions_are_loaded_or_rejected_with_a_position(tmp_path_factory, seed, ops):
    check(tmp_path_factory.getbasetemp() / "fuzz.yaml", mutate(seed, ops))


@pytest.mark.slow
@settings(max_examples=20_000, **FUZZ)
@given(seed=st.sampled_from(SEEDS), ops=mutations(12))
def test_mutated_missions_heavy(tmp_path_factory, seed, ops):
    check(tmp_path_factory.getbasetemp() / "fuzz_heavy.yaml", mutate(seed, ops))


def test_mutations_change_the_text():
    seed = SEEDS[0]
    assert mutate(seed, [("delete", 0, 0, "x")]) != seed
    assert mutate(seed, [("insert", 3, 0, "{")]).splitlines()[3].startswith("{")
