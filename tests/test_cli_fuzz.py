"""Every command under bad input (issue 17): random bytes, truncated and mutated missions,
scenarios, fault files and waypoint files, and bad option values.

Each case runs the real command in-process (click's runner) and must end without a traceback
and without exit 3: exit 2 names the file or the option that is wrong, and leaves nothing
partial behind (no ``-o`` output, no campaign folder); a mutant that is still valid may
succeed (0) or fail as a mission (1).  Commands that would fly or run a campaign are given
only what must be refused before anything runs, or ``--dry-run``, which checks everything and
exits.  1000 cases by default, 10 000 with ``-m slow``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from icedock.app import campaign
from icedock.app.cli import main
from icedock.config import InputError
from test_missions_fuzz import ODDITIES, STRUCTURAL, VALUES, mutate

ROOT = Path(__file__).parent.parent
MISSIONS = sorted((ROOT / "missions").rglob("*.yaml")) + sorted(
    (ROOT / "tests" / "conformance").glob("[!e]*.yaml")
)
XML_MISSIONS = sorted((ROOT / "missions").rglob("*.xml"))
SCENARIOS = sorted((ROOT / "sim" / "scenarios").glob("*.yaml"))
FAULTS = sorted((ROOT / "sim" / "fault_specs").glob("*.yaml"))
WAYPOINTS = [ROOT / "core" / "app" / "data" / "fig7_series.yaml"]
CASES_FILE = [ROOT / "core" / "app" / "data" / "fault_cases.yaml"]

# commands that read a mission file: (arguments before the file, arguments after, -o output?)
MISSION_COMMANDS = [
    (["validate"], [], False),
    (["validate", "--json"], [], False),
    (["tree"], [], False),
    (["tree", "--dot"], [], False),
    (["fmt"], [], False),
    (["tick", "--max-ticks", "20"], [], False),
    (["tick", "--json", "--max-ticks", "20"], [], False),
    (["export-xml"], ["-o"], True),
    (["run", "--dry-run"], [], False),
]
# options and values their parser must refuse
BAD_OPTIONS = [
    (["run", "--dry-run", "missions/basin_docking.yaml"], "--seed", ["-1", "abc", "1.5", "nan"]),
    (
        ["run", "--dry-run", "missions/basin_docking.yaml"],
        "--max-sim-time",
        ["nan", "inf", "-3", "0", "x"],
    ),
    (
        ["run", "--dry-run", "missions/basin_docking.yaml"],
        "--camera",
        ["rendered", "", "GEOMETRIC "],
    ),
    (["run", "--dry-run", "missions/basin_docking.yaml"], "--image-quality", ["0", "101", "hi"]),
    (["run", "--dry-run", "missions/basin_docking.yaml"], "--image-rate", ["-1", "nan", "fast"]),
    (["tick", "missions/examples/retry_demo.yaml"], "--step-ms", ["0", "-5", "1e3", "x"]),
    (["tick", "missions/examples/retry_demo.yaml"], "--max-ticks", ["0", "nan", ""]),
    (["tick", "missions/examples/retry_demo.yaml"], "--set", ["novalue", "=3", ""]),
    (["campaign"], "--series", ["0", "-2", "many", "1.5"]),
    (["campaign"], "--seed", ["-1", "x"]),
    (["campaign"], "--workers", ["0", "-1", "two"]),
    (["campaign"], "--protocol", ["papr", "", "faults2"]),
    (["campaign"], "--config", ["paper_replica", "ICEDOCK"]),
    (["campaign"], "--backend", ["dask", ""]),
    (["nodes"], "--format", ["yaml", ""]),
]
RANDOM_WORDS = ["Sequense", "x", "1e309", "{", "", "ü", "--", "\x00"]


def _mutant(rng: np.random.Generator, source: Path) -> bytes:
    """Random bytes, a truncated copy or a mutated copy of ``source``."""
    kind = rng.integers(3)
    text = source.read_text()
    if kind == 0:
        return rng.bytes(int(rng.integers(1, 400)))
    if kind == 1:
        return text[: int(rng.integers(0, len(text) + 1))].encode()
    ops = []
    for _ in range(int(rng.integers(1, 5))):
        op = "replace" if rng.random() < 0.5 else str(rng.choice(STRUCTURAL))
        token = str(rng.choice(VALUES + ODDITIES))
        ops.append((op, int(rng.integers(1000)), int(rng.integers(1000)), token))
    return mutate(text, ops).encode()


def _named(result, *names: str) -> bool:
    return any(n and n in result.output + result.stderr for n in names)


def _check(result, *names: str) -> None:
    """No traceback, never an internal error; bad input names what is bad.  Exit 3 is tick's
    for a fault the mutated tree met (a script's type error), each printed."""
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        result.exception,
        result.stderr,
    )
    assert "Traceback" not in result.output + result.stderr
    faulted = result.exit_code == 3 and result.stderr.startswith("fault: ")
    assert result.exit_code in (0, 1, 2) or faulted, (result.exit_code, result.stderr)
    if result.exit_code == 2:
        assert _named(result, *names), (names, result.stderr)


def _still_valid(loader, path: Path) -> bool:
    try:
        loader(path)
    except InputError:
        return False
    return True


def one_case(rng: np.random.Generator, tmp: Path, runner: CliRunner) -> None:
    kind = int(rng.integers(6))
    if kind <= 1:  # a mission file, YAML or XML, to a mission command
        xml = kind == 1
        source = (
            XML_MISSIONS[rng.integers(len(XML_MISSIONS))]
            if xml
            else MISSIONS[rng.integers(len(MISSIONS))]
        )
        path = tmp / ("m.xml" if xml else "m.yaml")
        path.write_bytes(_mutant(rng, source))
        before, after, writes = MISSION_COMMANDS[rng.integers(len(MISSION_COMMANDS))]
        out = tmp / "new" / "out.xml"
        args = [*before, str(path), *(after + [str(out)] if writes else [])]
        result = runner.invoke(main, args)
        _check(result, str(path))
        if writes:
            assert out.exists() == (result.exit_code == 0)
            out.unlink(missing_ok=True)
    elif kind == 2:  # a scenario or fault file to run --dry-run
        scenario = rng.random() < 0.5
        source = (SCENARIOS if scenario else FAULTS)[0 if scenario else rng.integers(len(FAULTS))]
        path = tmp / ("s.yaml" if scenario else "f.yaml")
        path.write_bytes(_mutant(rng, source))
        option = "--scenario" if scenario else "--faults"
        result = runner.invoke(
            main, ["run", "--dry-run", "missions/basin_docking.yaml", option, str(path)]
        )
        _check(result, str(path))
    elif kind == 3:  # a waypoints or fault-cases file to campaign: only what must be refused
        waypoints = rng.random() < 0.5
        path = tmp / "w.yaml"
        path.write_bytes(_mutant(rng, (WAYPOINTS if waypoints else CASES_FILE)[0]))
        loader = campaign.load_plan if waypoints else campaign.load_fault_cases
        if _still_valid(loader, path):
            return  # it would start a campaign: another test runs those
        out = tmp / "camp"
        args = ["campaign", "--out", str(out)]
        args += (
            ["--waypoints", str(path)]
            if waypoints
            else ["--protocol", "faults", "--faults", str(path)]
        )
        result = runner.invoke(main, args)
        _check(result, str(path))
        assert result.exit_code == 2 and not out.exists()
    else:  # a bad option value
        base, option, values = BAD_OPTIONS[rng.integers(len(BAD_OPTIONS))]
        value = (
            str(rng.choice(values + RANDOM_WORDS))
            if rng.random() < 0.2
            else str(rng.choice(values))
        )
        out = tmp / "camp"
        args = [*base, option, value] + (["--out", str(out)] if base == ["campaign"] else [])
        result = runner.invoke(main, args)
        if value in values:  # a value the parser must refuse
            assert result.exit_code == 2, (args, result.output, result.stderr)
        _check(result, option)
        assert not out.exists() or result.exit_code != 2


def fuzz(cases: int, seed: int, tmp: Path, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)  # the option cases name packaged missions by relative path
    runner = CliRunner()
    rng = np.random.default_rng(seed)
    for _ in range(cases):
        one_case(rng, tmp, runner)


def test_every_command_survives_1000_bad_inputs(tmp_path, monkeypatch):
    fuzz(1000, 17, tmp_path, monkeypatch)


@pytest.mark.slow
def test_every_command_survives_10000_bad_inputs(tmp_path, monkeypatch):
    fuzz(10_000, 1017, tmp_path, monkeypatch)
