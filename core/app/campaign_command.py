"""``icedock campaign``: docking campaigns with the paper's protocol (see campaign.py).

icedock campaign --protocol paper --series 50 --workers 2 --out campaigns/paper
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import traceback
from contextlib import contextmanager
from pathlib import Path

import click
from icedock.app import campaign
from icedock.app.exits import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK
from icedock.config import InputError
from tqdm import tqdm


@contextmanager
def _environment(values: dict[str, str]):
    """``os.environ`` with ``values`` while workers are spawned (they inherit it), then as
    it was."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _series_task(args: tuple) -> dict:
    """A worker's task (module level, so spawn can pickle it)."""
    spec, index, mission = args
    return campaign.run_series(spec, index, Path(mission))


@click.command("campaign")
@click.option(
    "--protocol",
    type=click.Choice(sorted(campaign.PROTOCOLS)),
    default="paper",
    show_default=True,
    help="paper: markers in localization and as confirmation; occluded: every marker "
    "detection withheld, conditions reduced to the glideslope.",
)
@click.option(
    "--config",
    "config_name",
    type=click.Choice(["icedock", "paper-replica"]),
    default="icedock",
    show_default=True,
    help="icedock's defaults, or the paper's estimator choices (per-frame markers, no USBL).",
)
@click.option(
    "--faults",
    type=click.Path(dir_okay=False, path_type=Path),
    help="a fault file every series runs under (instead of the protocol's own)",
)
@click.option(
    "--waypoints",
    type=click.Path(dir_okay=False, path_type=Path),
    help="the series' waypoints and depths (default: the paper's fig. 7 series)",
)
@click.option("--series", type=click.IntRange(min=1), default=1, show_default=True)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="worker processes (default: all cores)",
)
@click.option(
    "--camera", type=click.Choice(["geometric", "render"]), default="geometric", show_default=True
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("campaign"),
    show_default=True,
    help="the folder of campaign.sqlite, report.json, report.md and the plots; a campaign "
    "started again with the same --out resumes",
)
def campaign_cmd(protocol, config_name, faults, waypoints, series, seed, workers, camera, out):
    """Run docking series in parallel and report the success rate with its Wilson interval.

    Each series flies the waypoints file's sequences back to back on one estimate; each
    sequence is judged by the simulator.  Examples:

    \b
      icedock campaign --series 2 --workers 2 --out /tmp/c     # 20 sequences
      icedock campaign --protocol occluded --series 20 --out campaigns/occluded
    """
    spec = campaign.CampaignSpec(
        protocol=protocol,
        config=config_name,
        camera=camera,
        seed=seed,
        series=series,
        waypoints=waypoints or campaign.default_waypoints(),
        faults=faults,
    )
    try:
        plan = campaign.load_plan(spec.waypoints)
        fault_path = campaign.fault_file(spec)
        if fault_path is not None:
            from icedock.sim.faults import load_faults

            load_faults(fault_path)  # bad files stop here, before anything is written
        key = spec.key()
    except InputError as exc:
        for d in exc.diagnostics:
            click.echo(f"error: {d}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    out.mkdir(parents=True, exist_ok=True)
    mission = out / f"series_{protocol}.yaml"
    mission.write_text(campaign.series_mission(plan, protocol), encoding="utf-8")
    store = campaign.Store(out / "campaign.sqlite")
    try:
        store.register(spec)
        todo = [i for i in range(series) if i not in store.done(key)]
        _run(spec, key, todo, str(mission), workers or os.cpu_count() or 1, store)
        rep = campaign.write_report(spec, store, key, out)
    except KeyboardInterrupt:
        click.echo(f"interrupted: the finished series are in {out}; run again to resume", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except Exception:
        click.echo("internal error:\n" + traceback.format_exc(), err=True)
        sys.exit(EXIT_INTERNAL)
    finally:
        store.close()
    lo, hi = rep["wilson_95"]
    click.echo(
        f"{rep['successes']}/{rep['n']} sequences docked ({100 * (rep['success_rate'] or 0):.1f} %,"
        f" Wilson 95 % {100 * lo:.1f}-{100 * hi:.1f} %), {rep['false_claims']} false claims;"
        f" {out / 'report.md'}"
    )
    sys.exit(EXIT_OK)


def _run(spec, key: str, todo: list[int], mission: str, workers: int, store) -> None:
    """The series still to do, in spawned workers, each stored as it finishes."""
    if not todo:
        return
    bar = tqdm(total=len(todo), unit="series", file=sys.stderr, disable=not sys.stderr.isatty())
    tasks = [(spec, i, mission) for i in todo]
    ctx = multiprocessing.get_context("spawn")  # GL is not fork-safe
    with _environment(campaign.worker_environment()):
        pool = ctx.Pool(min(workers, len(todo)), maxtasksperchild=1)
    try:
        for result in pool.imap_unordered(_series_task, tasks):
            store.add_series(key, result)
            bar.update(1)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
        bar.close()
