"""``icedock replay``: the localization service alone over a sensor log (see replay.py)."""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import click
import numpy as np
from icedock.app import jsonout
from icedock.app.params import FOLDER, INPUT_FILE, PathOption, check_writable, say_rig_keys

LOG = click.argument("log", type=PathOption(regular=True))
TOPICS = click.option(
    "--topics",
    "topic_map",
    type=INPUT_FILE,
    help="LOG is a ROS 2 bag (MCAP or sqlite3): this topic map names its topics, frames and "
    "setup file (docs/localization_eval.md)",
)


def read_input(log: Path, topic_map: Path | None, notes: bool = True):
    """An icedock sensor log, or a ROS 2 bag read through its topic map (its ``notes`` said
    on stderr: by the command's own read, not again by each worker's)."""
    if topic_map is None:
        from icedock.app.sensor_log import _bad, read_log

        if log.is_dir():  # a ROS 2 bag is a folder; an icedock log, a file
            raise _bad(
                log,
                "a folder: a ROS 2 bag is read with --topics TOPIC_MAP (its topics,"
                " frames and setup; docs/localization_eval.md)",
            )
        return read_log(log)
    from icedock.app.ros_bag import read_bag

    bag = read_bag(log, topic_map)
    if notes:
        say_notes(log, bag.run["notes"])
    return bag


def say_notes(log: Path, notes: list[str]) -> None:
    """What a user should know of what was read (``note: LOG: ...``), on stderr."""
    for note in notes:
        click.echo(f"note: {log}: {note}", err=True)


# why most of a stream can be rejected on a bag's clocks, and what to do about it
LOST_STREAM = {
    "future": "stamped after they arrived: is the sensor's clock ahead of the recorder's?",
    "stale": "arrived after the estimate had moved past their stamps: a latency beyond the"
    " configuration's fusion_lag (s), which --config can raise",
    "too_old": "arrived later after their stamps than the configuration's max_delay (s) of"
    " their sensor, which --config can raise",
    "invalid_time": "stamped with a time that is not a finite number",
    "malformed": "not the fields their sensor's samples hold",
}


def lost_streams(sensors: dict[str, Any]) -> list[str]:
    """A note for each sensor most of whose samples were rejected for one reason of a bag's
    clocks or contents (not of the filter's judgement: a χ² gate, no bottom lock): a replay
    that lost its IMU to a 2 ms clock skew ended with exit 0 and NEES 16 000 without a word."""
    notes = []
    for sensor, counts in sensors.items():
        for reason, n in counts["rejected"].items():
            if reason in LOST_STREAM and 2 * n > counts["samples"]:
                notes.append(
                    f"{n} of the {counts['samples']} {sensor} samples were rejected as {reason},"
                    f" {LOST_STREAM[reason]}"
                )
    return notes


def errors_in_words(metrics: dict[str, Any]) -> str:
    """A replay's errors: against truth, or against the USBL fixes when the log has no truth."""
    truth, fixes = metrics["truth"], metrics["usbl_fixes"]
    if truth["mean"] is not None:
        known, steps = metrics["truth_steps"], metrics["steps"]
        partial = f" (truth at {known} of the {steps} control steps)" if known < steps else ""
        return (
            f"error against truth mean {truth['mean']} m, max {truth['max']} m{partial};"
            f" NEES {metrics['nees_mean']} (9 dof)"
        )
    if fixes["mean"] is None:
        return "no truth in the log, and no USBL fix to measure against"
    return (
        f"no truth in the log; error against the USBL fixes mean {fixes['mean']} m,"
        f" max {fixes['max']} m"
    )


@click.command("replay")
@LOG
@click.option(
    "--aiding",
    type=click.Choice(["dr", "markers", "usbl", "full"]),
    default=None,
    help="the aiding set (Table I's rows: dead reckoning, +markers, +USBL, full)  "
    "[default: the run's own]",
)
@TOPICS
@click.option(
    "--config",
    "config_file",
    type=INPUT_FILE,
    help="a localization configuration (YAML, docs/localization.md) instead of the run's",
)
@click.option(
    "--out",
    type=FOLDER,
    default=Path("replay"),
    show_default=True,
    help="the folder of trajectory.csv and metrics.json",
)
def replay_cmd(
    log: Path, topic_map: Path | None, aiding: str | None, config_file: Path | None, out: Path
) -> None:
    """Run the localization service alone over LOG (an MCAP log from ``icedock run --log``),
    with no simulator, and write the estimated trajectory and its metrics against truth and
    against the USBL fixes.  With the run's own configuration the estimate is the run's.

    \b
    Examples:
      icedock run basin_docking --seed 1 --log out/run.mcap
      icedock replay out/run.mcap --aiding dr --out out/dr
    """
    from icedock.app.cli import handles_input_errors
    from icedock.app.replay import AIDING_SETS, replay
    from icedock.estimation.config import load_file

    check_writable("--out", out, folder=True)

    @handles_input_errors
    def load():  # everything read and checked before anything is written
        cfg = load_file(config_file) if config_file else None
        return read_input(log, topic_map), cfg

    contents, cfg = load()
    if config_file:
        say_rig_keys(config_file)
    result = replay(contents, aiding, cfg)
    out.mkdir(parents=True, exist_ok=True)
    used = AIDING_SETS[aiding] if aiding else (cfg or contents.setup.config).aiding
    metrics: dict[str, Any] = {
        "log": str(log),
        # the set as the CLI and table.json name it, whether --aiding, --config or the run's
        "aiding": next(name for name, value in AIDING_SETS.items() if value == used),
    }
    metrics |= result.metrics()
    say_notes(log, lost_streams(metrics["sensors"]))
    (out / "metrics.json").write_text(jsonout.dumps(metrics, indent=1) + "\n", encoding="utf-8")
    table = np.column_stack(
        [
            result.t,
            result.position,
            result.heading,
            result.sigma_position,
            result.truth_position,
        ]
    )
    header = "t_s,north_m,east_m,down_m,heading_rad,sigma_north_m,sigma_east_m,sigma_down_m,"
    header += "truth_north_m,truth_east_m,truth_down_m"
    np.savetxt(out / "trajectory.csv", table, delimiter=",", header=header, comments="")
    click.echo(f"{metrics['aiding']}: {errors_in_words(metrics)}; {out / 'metrics.json'}")


@click.command("eval-localization")
@LOG
@TOPICS
@click.option(
    "--out",
    type=FOLDER,
    default=Path("eval"),
    show_default=True,
    help="the folder of table.json, table.md, fig5.png and errors.png",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="processes replaying the four sets at once (default: all cores, at most 4)",
)
def eval_localization_cmd(
    log: Path, topic_map: Path | None, out: Path, workers: int | None
) -> None:
    """The paper's Table I on LOG: the four aiding sets (dead reckoning, +markers, +USBL,
    full) replayed over the same samples, their errors against truth and against the USBL
    fixes, heading and NEES, with a plot like fig. 5.

    \b
    Example:
      icedock run basin_docking --seed 1 --log out/run.mcap
      icedock eval-localization out/run.mcap --out out/eval
    """
    from icedock.app.cli import handles_input_errors
    from icedock.app.replay import evaluate, plot_evaluation, table_markdown

    check_writable("--out", out, folder=True)
    contents = handles_input_errors(read_input)(log, topic_map)  # all read before any write
    workers = workers or os.cpu_count() or 1
    if workers > 1:  # each worker reads the log itself; this process needs no copy
        del contents
        table, replays = evaluate(
            functools.partial(read_input, log, topic_map, notes=False), workers
        )
    else:
        table, replays = evaluate(contents, workers)
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.json").write_text(jsonout.dumps(table, indent=1) + "\n", encoding="utf-8")
    (out / "table.md").write_text(table_markdown(table, log.name), encoding="utf-8")
    plot_evaluation(replays, out)
    say_notes(log, lost_streams(table["full"]["sensors"]))  # every sensor is fused there
    for name, m in table.items():
        click.echo(f"{name:8s} {errors_in_words(m)}")
    click.echo(f"{out / 'table.md'}")
