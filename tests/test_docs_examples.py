"""Every mission and fault-spec example in the docs and the README is valid as written."""

import re
from pathlib import Path

import pytest
from icedock.missions import load
from icedock.sim.faults import load_faults_text

REPO = Path(__file__).parent.parent
DOCS = sorted((REPO / "docs").glob("*.md")) + [REPO / "README.md"]


def blocks(kind):
    for doc in DOCS:
        text = doc.read_text()
        for m in re.finditer(r"```yaml\n(.*?)```", text, re.S):
            block, line = m.group(1), text[: m.start()].count("\n") + 2
            if kind(block):
                yield pytest.param(block, id=f"{doc.name}:{line}")


@pytest.mark.parametrize("block", list(blocks(lambda b: "trees:" in b)))
def test_mission_examples_validate(block, tmp_path):
    path = tmp_path / "example.yaml"
    path.write_text(block)
    assert load(path).trees


@pytest.mark.parametrize("block", list(blocks(lambda b: re.match(r"\s*- \{type: ", b) is not None)))
def test_fault_examples_load(block):
    assert load_faults_text(block)


def test_examples_were_found():
    assert (
        len(list(blocks(lambda b: "trees:" in b))) >= 1
        and len(list(blocks(lambda b: "- {type: " in b))) >= 1
    )


@pytest.mark.parametrize("block", list(blocks(lambda b: b.startswith("- ") and "{type:" not in b)))
def test_tree_fragments_validate_as_a_sequence(block, tmp_path):
    path = tmp_path / "fragment.yaml"
    path.write_text(
        "main: M\ntrees:\n  M:\n    Sequence:\n"
        + "".join(f"      {line}\n" for line in block.splitlines())
    )
    assert load(path).trees
