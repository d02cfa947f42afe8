"""Numbers a user's file can hold that Python's arithmetic cannot: an integer of hundreds of
digits is no float (``math.isfinite`` raised OverflowError, exit 3 with a traceback, in a fault
file, a mission and ``icedock validate`` alike: an audit), and a 64-bit field holds no more."""

from __future__ import annotations

from pathlib import Path

from cli_runner import icedock

MISSION = Path(__file__).parent.parent / "missions" / "basin_docking.yaml"
BIG = "1" + "0" * 400


def test_an_integer_too_big_for_a_float_is_a_number_out_of_range_at_its_line(tmp_path):
    faults = tmp_path / "faults.yaml"
    faults.write_text(f"- {{type: dvl_dropout, start_s: {BIG}}}\n")
    res = icedock("run", MISSION, "--faults", faults, "--dry-run")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert f"{faults}:1:23: faults[0](dvl_dropout).start_s: expected a finite number" in res.stderr
    mission = tmp_path / "m.yaml"
    mission.write_text(f"main: M\ntrees:\n  M:\n    HoldPosition: {{duration_s: {BIG}}}\n")
    res = icedock("validate", mission)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert f"{mission}:4:32: trees.M/HoldPosition: parameter 'duration_s': expected a finite" in (
        res.stderr
    )
    assert len(res.stderr) < 400  # the number cut short in the message


def test_an_integer_beyond_64_bits_is_refused_and_a_date_is_shown_as_written(tmp_path):
    mission = tmp_path / "m.yaml"
    mission.write_text(
        "main: M\ntrees:\n  M:\n    RetryUntilSuccessful:\n"
        f"      num_attempts: {BIG}\n      child: AlwaysSuccess\n"
    )
    res = icedock("validate", mission)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert "parameter 'num_attempts': expected an integer within ±2^63" in res.stderr
    faults = tmp_path / "faults.yaml"
    faults.write_text("- {type: dvl_dropout, start_s: 2024-01-01}\n")
    res = icedock("run", MISSION, "--faults", faults, "--dry-run")
    assert res.returncode == 2 and "got 2024-01-01 (a date)" in res.stderr, res.stderr
