"""The paper's Table I in small (issue 16): a short survey under the lake's ice
(tests/missions/short_under_ice_survey.yaml, about 270 m) is logged, the four aiding sets are
replayed over the log, the paper's ordering holds (dead reckoning ≫ +markers > +USBL ≈ full),
and the replay with the run's own set is the run.  The full survey is a documented command
(docs/localization_eval.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_runner import icedock

HERE = Path(__file__).parent


pytestmark = pytest.mark.slow  # the short survey under the ice: 200 s (tests/test_lake_world.py
# and the eval-localization tests of test_sensor_log.py run by default)


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("survey")
    res = icedock(
        "run", HERE / "missions" / "short_under_ice_survey.yaml", "--seed", 1,
        "--log", out / "survey.mcap", "--summary", out / "summary.json",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    res = icedock("eval-localization", out / "survey.mcap", "--out", out / "eval")
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    return summary, json.loads((out / "eval" / "table.json").read_text())


def test_the_short_survey_docks_back_under_the_ice(survey):
    summary, _ = survey
    assert summary["outcome"] == "success"
    assert summary["docked"]["claimed"] and summary["docked"]["truth"]
    # out and back: the USBL fixed it all the way, the DVL kept lock over the bottom
    assert summary["sensors"]["usbl"]["samples"] > 300
    dvl = summary["sensors"]["dvl"]
    assert dvl["rejected"].get("no_bottom_lock", 0) < 0.05 * dvl["samples"]


def test_table_i_keeps_the_papers_ordering_and_the_replay_is_the_run(survey):
    _, table = survey
    mean = {k: row["truth"]["mean"] for k, row in table.items()}
    # dead reckoning drifts; the markers reset it only near the dock; USBL bounds it throughout
    assert mean["dr"] > 2.0 * mean["markers"] > 2.0 * 2.0 * mean["usbl"]
    # the markers add little to USBL: they are seen only in the dock's last metres
    assert abs(mean["full"] - mean["usbl"]) <= 0.5 * mean["usbl"]
    # the same ordering against the paper's pseudo-truth, the USBL fixes
    fixes = {k: row["usbl_fixes"]["mean"] for k, row in table.items()}
    assert fixes["dr"] > fixes["markers"] > fixes["usbl"]
    assert table["full"]["max_difference_from_run_m"] == 0.0
