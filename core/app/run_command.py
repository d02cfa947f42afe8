"""``icedock run``: fly one mission headless and report (see docs/run.md for the summary fields)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import signal
import socket
import sys
import urllib.parse

import click
from icedock.app import jsonout
from icedock.app.cli import PositiveFinite
from icedock.app.exits import (
    EXIT_BAD_INPUT,
    EXIT_FAILURE,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
)
from icedock.app.mission_commands import write_atomically
from icedock.app.params import (
    FILE,
    INPUT_FILE,
    SEED,
    MissionPath,
    check_writable,
    given,
    mission_label,
    say_rig_keys,
)
from icedock.config import InputError
from tqdm import tqdm

EXIT_BY_OUTCOME = {
    "success": EXIT_OK,
    "failure": EXIT_FAILURE,
    "timeout": EXIT_FAILURE,
    "error": EXIT_INTERNAL,
    "interrupted": EXIT_INTERRUPTED,
}


def listening_viewer(url: str | None) -> str | None:
    """A Rerun gRPC URL with something listening on it (checked now: an SDK streaming to a
    closed port would retry for the whole run and then wait on exit)."""
    if url is None:
        return None
    scheme: str | None
    host: str | None
    port: int | None
    try:  # urllib raises on a port out of range or not a number, a broken IPv6 address
        parts = urllib.parse.urlsplit(url)
        scheme, host, port = parts.scheme, parts.hostname, parts.port
    except ValueError:
        scheme = host = port = None
    if scheme not in ("rerun", "rerun+http", "rerun+https") or not host or port is None:
        raise click.BadParameter(
            f"{url!r} is not a Rerun gRPC URL such as rerun+http://127.0.0.1:9876/proxy",
            param_hint="--connect",
        )
    try:
        socket.create_connection((host, port), timeout=2.0).close()
    except OSError as exc:
        raise click.BadParameter(
            f"nothing listens at {url} ({exc.strerror or exc}); start a viewer "
            "(rerun, or icedock view) or use --live",
            param_hint="--connect",
        ) from None
    return url


def human_summary(s: dict) -> str:
    """The summary as ``icedock run`` prints it without ``--json``: a few lines for a person."""
    from icedock.app.runtime import FALSE_CLAIM

    loc = s["localization"]
    pe, he = loc["position_error_m"], loc["heading_error_deg"]
    lines = [
        f"outcome      {s['outcome']} (tree {s['tree_status']})"
        + (f": {s['last_error']}" if s["last_error"] else "")
        + (f": {FALSE_CLAIM}" if any(e.get("false_claim") for e in s["events"]) else "")
        + (f": --max-sim-time {s['sim_time_s']:g} s reached" if s["outcome"] == "timeout" else ""),
        f"time         {s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.1f} s"
        f" ({s['real_time_factor']}x real time)",
        (
            f"localization position error mean {pe['mean']:.3f} / p95 {pe['p95']:.3f} / max"
            f" {pe['max']:.3f} / final {pe['final']:.3f} m"
            + (
                f" (after 10 s: max {pe['after_convergence']['max']:.3f} m)"
                if pe["after_convergence"]["max"] is not None
                else ""
            )
            + f"; heading error mean {he['mean']:.2f} / max {he['max']:.2f} deg"
            if pe["mean"] is not None
            else "localization no estimate yet (the run ended in the rest before the start)"
        ),
    ]
    if s["attempts"]:
        tries = ", ".join(
            a["final_stage"] + (f" ({a['error']})" if a["error"] else "") for a in s["attempts"]
        )
        lines.append(
            f"docked       claimed {str(s['docked']['claimed']).lower()},"
            f" truth {str(s['docked']['truth']).lower()}; "
            f"attempts: {tries}"
        )
    for name, c in s["sensors"].items():
        extra = ", ".join(
            f"{k} "
            + (", ".join(f"{r} {n}" for r, n in v.items()) if isinstance(v, dict) else str(v))
            for k, v in c.items()
            if k != "samples" and v
        )
        lines.append(f"{name:<12} {c.get('samples', 0)} samples" + (f" ({extra})" if extra else ""))
    if s["faults"]:
        # a fault timed after the run's end (a time limit shorter than its start, a mission
        # done sooner) tested nothing: said, not left for the reader to work out
        unused = [
            f"faults[{i}] ({f['type']}) from {f['start_s']:g} s"
            for i, f in enumerate(s["faults"])
            if f.get("start_s", 0.0) >= s["sim_time_s"]
        ]
        lines.append(
            f"faults       {len(s['faults'])}"
            + (f"; never active, the run ended at {s['sim_time_s']:.1f} s: " if unused else "")
            + ", ".join(unused)
        )
    return "\n".join(lines)


@click.command("run")
@click.argument("mission", type=MissionPath())
@click.option(
    "--scenario",
    default=None,
    help=(
        "a packaged scenario (NAME or NAME:START, e.g. basin:docked) or a scenario file"
        "  [default: the mission's 'scenario:', else basin]"
    ),
)
@click.option(
    "--seed",
    type=SEED,
    default=0,
    show_default=True,
    help="the run is a pure function of mission, scenario, faults and seed",
)
@click.option(
    "--faults",
    type=INPUT_FILE,
    default=None,
    help="fault spec (YAML list)",
)
@click.option(
    "--localization",
    "localization_file",
    type=INPUT_FILE,
    default=None,
    help="the estimator's configuration (YAML, docs/localization.md), e.g. an IMU model to "
    "match the scenario's sensors  [default: icedock's]",
)
@click.option(
    "--camera",
    type=click.Choice(["render", "geometric"]),
    default="geometric",
    show_default=True,
    help="render: MuJoCo-rendered images through OpenCV's AprilTag detector (real, slower); "
    "geometric: the tags' corners projected, with the rendered detector's measured errors",
)
@click.option(
    "--record",
    type=FILE,
    default=None,
    help="write a Rerun recording (.rrd); see docs/recording.md",
)
@click.option(
    "--live",
    is_flag=True,
    help="stream the recording to a Rerun viewer it spawns (with --connect: to that one)",
)
@click.option(
    "--connect",
    "connect_url",
    metavar="URL",
    default=None,
    callback=lambda ctx, param, value: listening_viewer(value),
    help="stream to a Rerun viewer already listening, e.g. rerun+http://127.0.0.1:9876/proxy",
)
@click.option(
    "--image-quality",
    type=click.IntRange(1, 100),
    default=75,
    show_default=True,
    help="JPEG quality of recorded camera images",
)
@click.option(
    "--image-rate",
    type=PositiveFinite("Hz", minimum=0.01),
    default=5.0,
    show_default=True,
    metavar="HZ",
    help="recorded camera images per second (above the camera's 10 Hz: every frame)",
)
@click.option(
    "--no-images",
    is_flag=True,
    help="record no camera images (detections and outlines are still recorded)",
)
@click.option(
    "--summary",
    "summary_path",
    type=FILE,
    default=None,
    help="write the summary JSON here",
)
@click.option(
    "--log",
    "log_path",
    type=FILE,
    default=None,
    help="write an MCAP sensor log: every sample as received, the setup, the estimate and "
    "truth (icedock replay, eval-localization; docs/localization_eval.md)",
)
@click.option(
    "--max-sim-time",
    type=PositiveFinite(),
    default=3600.0,  # RunOptions.max_sim_time's (runtime is imported only when a run starts)
    show_default=True,
    help="simulated seconds before the run times out",
)
@click.option(
    "--tick-hz",
    type=PositiveFinite("Hz"),
    default=10.0,  # RunOptions.tick_hz's
    show_default=True,
    metavar="HZ",
    help="the tree's tick rate: the 50 Hz control rate over a whole number (50, 25, 10, 5, ...)",
)
@click.option(
    "--json", "as_json", is_flag=True, help="print the summary JSON instead of the human summary"
)
@click.option(
    "--dry-run",
    is_flag=True,
    help="check mission, scenario and faults together, report every error, and exit (0: ready)",
)
def run(
    mission,
    scenario,
    seed,
    faults,
    localization_file,
    camera,
    record,
    live,
    connect_url,
    image_quality,
    image_rate,
    no_images,
    summary_path,
    log_path,
    max_sim_time,
    tick_hz,
    as_json,
    dry_run,
):
    """Fly MISSION (YAML or BT.CPP XML) on the simulated vehicle's own estimate.

    Exit status: 0 the tree succeeded, 1 it failed, timed out or falsely claimed a docking, 2 bad
    input, 3 internal error (including a leaf that raised), 130 interrupted (its summary still
    written).

    \b
    Examples:
      icedock run basin_docking --seed 1 --record out/run.rrd --summary out/run.json
      icedock run mission.yaml --faults faults.yaml --camera render --live
      icedock run mission.yaml --dry-run     # check everything, fly nothing
    """
    from icedock.app.recording import spawn_viewer
    from icedock.app.runtime import RecordingOptions, RunOptions, files_read
    from icedock.app.runtime import run as run_mission

    if record is None and not live and connect_url is None:  # no recording to take them
        options = ("image_quality", "image_rate", "no_images")
        idle = ["--" + name.replace("_", "-") for name in options if given(name)]
        if idle:
            click.echo(
                f"error: {', '.join(idle)}: images are for a recording; give --record, --live"
                " or --connect",
                err=True,
            )
            sys.exit(EXIT_BAD_INPUT)
    outputs = {"--summary": summary_path, "--log": log_path, "--record": record}
    written = [(option, path.resolve()) for option, path in outputs.items() if path is not None]
    for (option, path), (other, same) in itertools.combinations(written, 2):
        if same == path:  # two writers of one file leave neither whole
            click.echo(f"error: {option} and {other} name one file, {path}", err=True)
            sys.exit(EXIT_BAD_INPUT)
    given_inputs = RunOptions(
        mission=mission, scenario=scenario, faults=faults, localization_file=localization_file
    )
    for (option, path), (name, source) in itertools.product(written, files_read(given_inputs)):
        if path == source:  # the run would replace what it reads
            click.echo(f"error: {option} names the {name} file it reads, {path}", err=True)
            sys.exit(EXIT_BAD_INPUT)
    for option, path in outputs.items():
        if path is not None:
            check_writable(option, path)
    if localization_file is not None:
        say_rig_keys(localization_file)
    if live and connect_url is None:
        try:
            connect_url = spawn_viewer()
        except RuntimeError as exc:
            click.echo(
                f"error: --live: {exc}; on a machine without a display, record with --record and "
                "open it with icedock view --web, or --connect to a viewer elsewhere",
                err=True,
            )
            sys.exit(EXIT_BAD_INPUT)
    recording = RecordingOptions(
        path=record,
        connect=connect_url,
        images=not no_images,
        image_quality=image_quality,
        image_rate_hz=image_rate,
    )
    opts = RunOptions(
        mission=mission,
        scenario=scenario,
        seed=seed,
        faults=faults,
        localization_file=localization_file,
        camera=camera,
        recording=recording,
        log=log_path,
        max_sim_time=max_sim_time,
        tick_hz=tick_hz,
    )
    if dry_run:
        from icedock.app.runtime import check

        problems = check(opts)
        if as_json:  # as validate --json: the whole report on stdout
            report = {"file": mission_label(opts.mission), "ok": not problems}
            report["problems"] = [dataclasses.asdict(d) for d in problems]
            click.echo(json.dumps(report, indent=2))
        for d in problems:
            click.echo(f"error: {d}", err=True)
        if problems:
            sys.exit(EXIT_BAD_INPUT)
        if not as_json:
            label = mission_label(opts.mission)
            click.echo(f"ok: {label}, its scenario and faults load and the run builds")
        sys.exit(EXIT_OK)
    bar = tqdm(
        total=round(max_sim_time),
        unit="sim s",
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
        leave=False,
        # the loop's own real-time factor in the postfix, not tqdm's rate beside it (that one
        # counts the setup too, and two rates disagreed on one line)
        bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} sim s [{elapsed}<{remaining}{postfix}]",
    )

    def progress(t, wall, node):
        bar.update(min(round(t), bar.total) - bar.n)  # update(), so tqdm has a rate for the ETA
        bar.set_postfix_str(f"{t / max(wall, 1e-9):.1f}x real time, {node}", refresh=True)

    try:
        summary = run_mission(opts, progress)
    except InputError as exc:
        for d in exc.diagnostics:
            click.echo(f"error: {d}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:  # before the loop started (once it runs, Run reports "interrupted")
        click.echo("interrupted before the run started", err=True)
        sys.exit(EXIT_INTERRUPTED)
    finally:
        bar.close()
    for sig in (signal.SIGINT, signal.SIGTERM):  # the run is over: its summary is written now
        signal.signal(sig, signal.SIG_IGN)
    text = jsonout.dumps(summary, indent=2, default=float)
    errors = list(summary["output_errors"])  # the run went on; that output stops where it failed
    if summary_path is not None:  # first: a closed or full stdout must not lose the result
        try:  # it was writable at the start; a disk that filled since leaves no half a file
            write_atomically(summary_path, text + "\n")
        except OSError as exc:
            errors.append(f"--summary {summary_path}: cannot write: {exc.strerror}")
        except InputError as exc:
            errors += [f"--summary {d.file}: {d.message}" for d in exc.diagnostics]
    click.echo(text if as_json else human_summary(summary))
    for error in errors:
        click.echo(f"error: {error}", err=True)
    if errors:
        sys.exit(EXIT_BAD_INPUT)
    sys.exit(EXIT_BY_OUTCOME[summary["outcome"]])
