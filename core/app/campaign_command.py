"""``icedock campaign``: docking campaigns with the paper's protocol (see campaign.py).

icedock campaign --protocol paper --series 50 --workers 2 --out campaigns/paper
"""

from __future__ import annotations

import collections
import dataclasses
import fcntl
import os
import sqlite3
import sys
from pathlib import Path
from typing import IO, Callable, Iterator, NoReturn

import click
from icedock.app import campaign, campaign_backends
from icedock.app.exits import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK
from icedock.app.params import FOLDER, INPUT_FILE, SEED, given
from icedock.config import Diagnostic, InputError
from tqdm import tqdm


@click.command("campaign")
@click.option(
    "--protocol",
    type=click.Choice(sorted(campaign.PROTOCOLS) + ["faults"]),
    default="paper",
    show_default=True,
    help="paper: markers in localization and as confirmation; occluded: every marker "
    "detection withheld, conditions reduced to the glideslope; faults: each case of the "
    "cases file (--faults, default core/app/data/fault_cases.yaml) in turn.",
)
@click.option(
    "--config",
    "config_name",
    type=click.Choice(["icedock", "paper-replica"]),
    default="icedock",
    show_default=True,
    help="icedock's defaults, or the paper's estimator choices (per-frame markers, no USBL, "
    "the 3 m/s DVL jump rule).",
)
@click.option(
    "--faults",
    type=INPUT_FILE,
    help="a fault file every series runs under (with the occluded protocol's occlusion); with "
    "--protocol faults, the cases file",
)
@click.option(
    "--waypoints",
    type=INPUT_FILE,
    help="the series' waypoints and depths (default: the paper's fig. 7 series)",
)
@click.option(
    "--series",
    type=click.IntRange(min=1, max=campaign.MAX_SERIES),
    default=1,
    show_default=True,
    help="series to fly (each the waypoints file's sequences, 10 for fig. 7); with --protocol "
    "faults, given, the series of every case (instead of the cases file's own)",
)
@click.option(
    "--seed",
    type=SEED,
    default=0,
    show_default=True,
    help="the campaign's seed: series i flies with SeedSequence([seed, i])",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="worker processes (default: all cores)",
)
@click.option(
    "--backend",
    type=click.Choice(["local", "ray"]),
    default="local",
    show_default=True,
    help="local: spawned worker processes; ray: Ray tasks (pip install 'icedock[ray]') on the "
    "cluster at --address, or on a local one of --workers CPUs started for the campaign",
)
@click.option(
    "--address",
    metavar="ADDR",
    help="a running Ray cluster's address (host:port, or 'auto'); only with --backend ray",
)
@click.option(
    "--camera",
    type=click.Choice(["geometric", "render"]),
    default="geometric",
    show_default=True,
    help="as icedock run --camera (render is about 4x slower)",
)
@click.option(
    "--out",
    type=FOLDER,
    default=Path("campaign"),
    show_default=True,
    help="the folder of campaign.sqlite, report.json, report.md and the plots; a campaign "
    "started again with the same --out resumes",
)
@click.option(
    "--record-failures",
    is_flag=True,
    help="record every series, and keep OUT/recordings/series_NNNN_CAMPAIGN.rrd of those with a"
    " failed sequence (icedock view FILE)",
)
def campaign_cmd(
    protocol,
    config_name,
    faults,
    waypoints,
    series,
    seed,
    workers,
    backend,
    address,
    camera,
    out,
    record_failures,
):
    """Run docking series in parallel and report the success rate with its Wilson interval.

    Each series flies the waypoints file's sequences back to back on one estimate; each
    sequence is judged by the simulator.  Examples:

    \b
      icedock campaign --series 2 --workers 2 --out /tmp/c     # 20 sequences
      icedock campaign --protocol occluded --series 20 --out campaigns/occluded
      icedock campaign --series 50 --backend ray --address 10.0.0.5:6379 --out c/paper
    """
    if address is not None and backend != "ray":
        click.echo("error: --address needs --backend ray", err=True)
        sys.exit(EXIT_BAD_INPUT)
    base = campaign.CampaignSpec(
        protocol="paper" if protocol == "faults" else protocol,
        config=config_name,
        camera=camera,
        seed=seed,
        series=series,
        waypoints=waypoints or campaign.default_waypoints(),
        faults=None if protocol == "faults" else faults,
    )
    try:  # every input checked before anything is written
        plan = campaign.load_plan(base.waypoints)
        cases = (
            campaign.load_fault_cases(faults or campaign.default_fault_cases())
            if protocol == "faults"
            else None
        )
        if cases is not None and given("series"):
            cases = [dataclasses.replace(case, series=series) for case in cases]
        if base.faults is not None:
            from icedock.sim.faults import load_faults

            load_faults(base.faults, campaign.fault_targets())
        _refuse_inputs_among_outputs(out, base.protocol, cases, waypoints, faults)
    except InputError as exc:
        for d in exc.diagnostics:
            click.echo(f"error: {d}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    try:  # the backend joined before anything is written, too
        with campaign_backends.connected(backend, workers or os.cpu_count() or 1, address) as run:
            rep = _fly(out, base, plan, cases, run, record_failures)
    except campaign_backends.WorkerLost as exc:  # not the input's fault
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_INTERNAL)
    except campaign_backends.BackendError as exc:  # also a result of other code, the series kept
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:  # while Ray starts: the series' own interrupt is _fly's
        click.echo("interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    lo, hi = rep["wilson_95"]
    click.echo(
        f"{rep['successes']}/{rep['n']} sequences docked ({100 * (rep['success_rate'] or 0):.1f} %,"
        f" Wilson 95 % {100 * lo:.1f}-{100 * hi:.1f} %), {rep['false_claims']} false claims;"
        f" {out / 'report.md'}"
    )
    sys.exit(EXIT_OK)


def _fly(
    out: Path,
    base: campaign.CampaignSpec,
    plan,
    cases: list[campaign.FaultCase] | None,
    run: Callable[[list[campaign.SeriesTask]], Iterator[dict]],
    record_failures: bool,
) -> dict:
    """The campaign's series flown with ``run`` (those not yet in OUT/campaign.sqlite), stored
    as they arrive, and its report written; exit 2 or 130 with the finished series kept."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out)  # held to the exit: one campaign at a time in a folder
        # the database first: one sqlite cannot read is refused with nothing else written
        store = campaign.Store(out / "campaign.sqlite")
        mission = out / f"series_{base.protocol}.yaml"
        mission.write_text(campaign.series_mission(plan, base.protocol), encoding="utf-8")
        specs = {None: base} if cases is None else _case_specs(base, cases, out)
    except OSError as exc:
        click.echo(f"error: --out {out}: cannot write: {exc.strerror or exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except sqlite3.DatabaseError as exc:
        _bad_database(out, exc)
    try:
        recordings = out / "recordings" if record_failures else None
        if recordings is not None:
            recordings.mkdir(exist_ok=True)
        tasks, folders, labels = [], {}, {}
        for name, spec in specs.items():
            key = store.register(spec)
            labels[key] = f"{name}: " if name else ""
            if recordings is not None:
                folders[key] = recordings / name if name else recordings
                folders[key].mkdir(exist_ok=True)
            tasks += campaign.series_tasks(spec, key, store.done(key), recordings is not None)
        unflown = _store_all(run(tasks), len(tasks), store, folders, labels) if tasks else []
        if cases is None:
            rep = campaign.write_report(base, store, base.key(), out)
        else:
            by_case = {c.name: (specs[c.name], c.faults_yaml) for c in cases}
            rep = campaign.write_faults_report(base, by_case, store, out)
        if unflown:  # the report holds the others
            errors = sorted({e for r in unflown for e in r["errors"]})
            click.echo(
                f"error: {len(unflown)} of {len(tasks)} series could not start, and are not"
                f" stored: {'; '.join(errors)}; fix that and run again to fly them",
                err=True,
            )
            sys.exit(EXIT_INTERNAL)
    except sqlite3.DatabaseError as exc:
        _bad_database(out, exc)
    except OSError as exc:  # a folder where a report goes, a full disk: the series are kept
        where = exc.filename or out
        click.echo(
            f"error: {where}: cannot write: {exc.strerror or exc}; the finished series are in"
            f" {out / 'campaign.sqlite'}",
            err=True,
        )
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        click.echo(f"interrupted: the finished series are in {out}; run again to resume", err=True)
        sys.exit(EXIT_INTERRUPTED)
    finally:
        store.close()
        lock.close()
    return rep


def _refuse_inputs_among_outputs(out: Path, protocol: str, cases, *inputs: Path | None) -> None:
    """An input file the campaign would overwrite (its waypoints kept as OUT/series_paper.yaml)
    is refused before anything is written: InputError naming it."""
    from icedock.app.campaign_plots import PLOTS

    names = ["campaign.sqlite", f"series_{protocol}.yaml", "report.json"]
    names += ["report.md", *PLOTS, *(f"faults/{c.name}.yaml" for c in cases or ())]
    written = {(out / n).resolve() for n in names}
    for path in inputs:
        if path is not None and path.resolve() in written:
            message = f"the campaign writes this file in --out {out}: move it, or give another"
            raise InputError([Diagnostic(str(path), 1, 1, f"{message} --out")])


def _lock(out: Path) -> IO[bytes]:
    """OUT/campaign.sqlite, locked for this process with flock (released when it exits, however
    it ends; sqlite's own locks are fcntl's, which flock does not touch); exit 2 if another
    campaign holds it: two would store the same series twice."""
    lock = (out / "campaign.sqlite").open("ab")  # created empty if new: what sqlite makes
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        click.echo(
            f"error: --out {out}: another campaign is running in this folder; wait for it to"
            " end, or give another --out",
            err=True,
        )
        sys.exit(EXIT_BAD_INPUT)
    return lock


def _bad_database(out: Path, exc: sqlite3.DatabaseError) -> NoReturn:
    """A campaign.sqlite that sqlite cannot read: named, and left as it is."""
    if isinstance(exc, sqlite3.OperationalError) and "locked" in str(exc):
        click.echo(
            f"error: {out / 'campaign.sqlite'}: locked by another program for"
            f" {campaign.STORE_LOCK_WAIT_S:g} s (a reader holding a transaction open?); close it"
            " and run again to resume",
            err=True,
        )
        sys.exit(EXIT_BAD_INPUT)
    click.echo(
        f"error: {out / 'campaign.sqlite'}: not a readable campaign database ({exc}); it is left"
        " untouched: move it away to start afresh, or restore a copy",
        err=True,
    )
    sys.exit(EXIT_BAD_INPUT)


def _case_specs(base, cases, out: Path) -> dict:
    """One campaign per case of the faults protocol, its faults written to OUT/faults/."""
    folder = out / "faults"
    folder.mkdir(exist_ok=True)
    specs = {}
    for case in cases:
        path = folder / f"{case.name}.yaml"
        path.write_text(case.faults_yaml, encoding="utf-8")
        specs[case.name] = dataclasses.replace(base, series=case.series, faults=path)
    return specs


def _store_all(
    results, count: int, store, folders: dict[str, Path], labels: dict[str, str]
) -> list[dict]:
    """Store each series' result as it arrives (its recording, if it sent one, into its
    campaign's folder), with a progress bar; refuse results of other code; return those that
    could not start (not stored).  Without a terminal (a log file, a batch job) the bar is a
    line per series, so a long campaign's log shows where it is."""
    mine = campaign.code_version()
    unflown = []
    with tqdm(total=count, unit="series", file=sys.stderr, disable=not sys.stderr.isatty()) as bar:
        for done, result in enumerate(results, start=1):
            if result["code_version"] != mine:
                raise campaign_backends.BackendError(
                    f"a worker runs icedock {result['code_version']}, this is {mine}: install "
                    "the same icedock on every node"
                )
            if result["outcome"] == "interrupted":  # a SIGINT that reached a worker alone: a
                raise KeyboardInterrupt  # user's interrupt, not a result (a resume flies it)
            if result["outcome"] == campaign.NOT_STARTED:
                unflown.append(result)
            else:
                if result["recording"] is not None:
                    path = folders[result["key"]] / campaign.recording_name(result)
                    path.write_bytes(result["recording"])
                store.add_series(result["key"], result)
            bar.update(1)
            if bar.disable:
                click.echo(
                    f"{labels.get(result['key'], '')}{_series_line(result)} [{done}/{count}]",
                    err=True,
                )
    return unflown


def _series_line(result: dict) -> str:
    """``series 3: 9/10 docked (1 localization_divergence), 624 s``."""
    if result["outcome"] == campaign.NOT_STARTED:
        return f"series {result['index']}: could not start ({'; '.join(result['errors'])})"
    sequences = result["sequences"]
    docked = sum(s["outcome"] == "success" for s in sequences)
    failed = collections.Counter(
        s["failure_class"] or s["outcome"] for s in sequences if s["outcome"] != "success"
    )
    why = " (" + ", ".join(f"{n} {c}" for c, n in sorted(failed.items())) + ")" if failed else ""
    return (
        f"series {result['index']}: {docked}/{len(sequences)} docked{why}, {result['wall_s']:.0f} s"
    )
