"""``icedock campaign``: a small campaign's report, its Wilson interval, its plots; resume after a
SIGKILL counts every sequence once and gives the report of an uninterrupted campaign (made with
another number of workers); bad input stops before anything is written."""

from __future__ import annotations

import fcntl
import json
import math
import os
import secrets
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from cli_runner import icedock
from icedock.app import campaign
from icedock.app.campaign_plots import PLOTS
from icedock.config import InputError

# one sequence a series (the fig. 7 waypoint 30° to starboard, 1.5 m): ≈ 100 s simulated each
ONE = "waypoints:\n  - {name: p30, x: 6.06, y: 3.50}\ndepths_m: [1.5]\n"


def wilson_closed_form(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson (1927): (p + z²/2n ± z √(p(1−p)/n + z²/4n²)) / (1 + z²/n)."""
    p = k / n
    centre, half = p + z * z / (2 * n), z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)


@pytest.mark.parametrize("k, n", [(194, 201), (73, 76), (10, 10), (0, 5), (37, 50)])
def test_wilson_interval_is_the_closed_form(k, n):
    np.testing.assert_allclose(campaign.wilson(k, n), wilson_closed_form(k, n), atol=1e-6)


def small_campaign(root, out, *options, **run):
    """The small campaign (two one-sequence series of ONE, in root/one.yaml) into ``out``."""
    res = icedock(
        "campaign",
        "--waypoints",
        str(root / "one.yaml"),
        "--series",
        "2",
        *options,
        "--out",
        str(out),
        **run,
    )
    assert res.returncode == 0, res.stderr
    return res


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Two one-sequence series, two workers, uninterrupted."""
    root = tmp_path_factory.mktemp("campaign")
    (root / "one.yaml").write_text(ONE)
    out = root / "ref"
    return root, out, small_campaign(root, out, "--workers", "2")


def test_a_small_campaign_reports_every_sequence_judged_with_plots(reference):
    _, out, res = reference
    rep = json.loads((out / "report.json").read_text())
    assert rep["protocol"] == "paper" and rep["config"] == "icedock" and rep["n"] == 2
    assert rep["successes"] == sum(s["outcome"] == "success" for s in rep["sequences"])
    assert rep["success_rate"] == pytest.approx(rep["successes"] / rep["n"])
    np.testing.assert_allclose(rep["wilson_95"], wilson_closed_form(rep["successes"], 2), atol=1e-6)
    assert set(rep["failure_classes"]) == set(campaign.FAILURE_CLASSES)
    assert sum(rep["failure_classes"].values()) == rep["n"] - rep["successes"]
    assert rep["false_claims"] == 0
    for s in rep["sequences"]:
        assert s["waypoint"] == "p30" and s["depth"] == 1.5 and s["attempts"] >= 1
        seed = campaign.CampaignSpec("paper", seed=rep["seed"]).series_seed(s["series"])
        assert (s["seed"], s["config"], s["code_version"]) == (seed, "icedock", rep["code_version"])
        if s["outcome"] == "success":
            assert s["failure_class"] is None and 0 < s["docking_time_s"] < s["end_s"]
    assert f"{rep['successes']}/2 sequences docked" in res.stdout
    # no terminal here, so a line per series as it is stored instead of the progress bar
    for i in (0, 1):
        docked = sum(s["outcome"] == "success" for s in rep["sequences"] if s["series"] == i)
        assert f"series {i}: {docked}/1 docked" in res.stderr, res.stderr
    assert "[2/2]" in res.stderr
    assert "| the paper (sec. V) | 201 | 194 |" in (out / "report.md").read_text()
    for name in ("trajectories.png", "success.png", "docking_times.png", "errors.png"):
        image = matplotlib.image.imread(out / name)
        assert image.shape[0] > 200 and image.shape[1] > 200
        assert image[..., :3].std() > 0.05, name  # something drawn, not a blank canvas


def test_a_report_that_cannot_be_written_is_said_and_the_series_are_kept(reference, tmp_path):
    """An audit: a folder where report.json goes (or a full disk) ended in a traceback."""
    root, ref, _ = reference
    out = tmp_path / "copy"
    shutil.copytree(ref, out)
    (out / "report.json").unlink()
    (out / "report.json").mkdir()
    res = icedock(
        "campaign", "--waypoints", str(root / "one.yaml"), "--series", "2", "--out", str(out)
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{out / 'report.json'}: cannot write: Is a directory" in res.stderr
    with sqlite3.connect(out / "campaign.sqlite") as con:  # the resume flew nothing and kept all
        assert con.execute("SELECT COUNT(*) FROM series").fetchone() == (2,)


def test_the_top_view_stays_on_the_basin_when_an_estimate_diverges():
    from icedock.app.campaign_plots import VIEW_MARGIN, top_view
    from icedock.sim.scenario import load_scenario

    basin = load_scenario("basin")
    # (t, truth n/e, estimate n/e, error): one series docks, one's estimate runs 10 km away
    near = [[0.0, 5.0, 0.0, 5.0, 0.1, 0.1], [10.0, 8.0, 0.0, 8.0, 0.0, 0.0]]
    away = [[0.0, 5.0, 0.0, 5.0, 0.0, 0.0], [10.0, 8.0, 0.0, 8000.0, 6000.0, 1e4]]
    ax = top_view({0: near, 1: away}, basin).axes[0]
    half_width = (1 + VIEW_MARGIN) * basin.basin.width / 2
    np.testing.assert_allclose(ax.get_xlim(), (-half_width, half_width))
    assert "the estimates of 1 series leave the view" in ax.get_title()
    assert "leave" not in top_view({0: near}, basin).axes[0].get_title()


def children(pid: int) -> list[int]:
    """Every child of ``pid``'s threads (the executor spawns its workers from a thread)."""
    return [
        int(c)
        for task in Path(f"/proc/{pid}/task").iterdir()
        for c in (task / "children").read_text().split()
    ]


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except FileNotFoundError:  # gone meanwhile
        return b""


def alive(pid: int) -> bool:
    """Running: a zombie (exited, not yet reaped by whatever adopted it) is not."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def first_series_stored(parent: subprocess.Popen, db: Path, poll=lambda: None) -> None:
    """Wait (up to 300 s) until the campaign ``parent`` has stored its first series in ``db``,
    calling ``poll`` at every look; the campaign must not end first."""
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        poll()
        if db.exists():
            with sqlite3.connect(db) as con:
                if con.execute("SELECT count(*) FROM series").fetchone()[0] >= 1:
                    return
        assert parent.poll() is None, "the campaign ended before it could be killed"
        time.sleep(0.1)
    raise AssertionError("no series stored within 300 s")


@pytest.mark.parametrize(
    "kill",
    [signal.SIGKILL, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)],  # 48 s, 75 s
    ids=["SIGKILL", "SIGTERM"],
)
def test_a_killed_campaign_resumes_and_counts_each_sequence_once(reference, kill):
    """SIGKILL cannot be handled: the stored series must survive it, and the worker flying the
    next series sees its campaign gone and stops.  SIGTERM (``timeout``, a batch system) is an
    interrupt: exit 130, and the worker stops with the campaign.  Neither leaves it running on,
    orphaned (within 30 s: the worker checks at every tick of the tree, 0.1 s simulated)."""
    root, ref, _ = reference
    out = root / f"killed_{kill.name}"
    args = [sys.executable, "-m", "icedock", "campaign", "--waypoints", str(root / "one.yaml")]
    args += ["--series", "2", "--workers", "1", "--out", str(out)]
    parent = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    db = out / "campaign.sqlite"
    first_series_stored(parent, db)
    workers = children(parent.pid)
    os.kill(parent.pid, kill)
    parent.wait(timeout=60)
    if kill == signal.SIGTERM:
        assert parent.returncode == 130
    deadline = time.monotonic() + 30
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [w for w in workers if alive(w)], "orphaned workers"
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT count(*) FROM series").fetchone()[0] == 1
        assert con.execute("SELECT count(*) FROM sequences").fetchone()[0] == 1
    res = icedock(*args[3:])
    assert res.returncode == 0, res.stderr
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT count(*) FROM sequences").fetchone()[0] == 2
    # one worker, resumed, against two workers in one go: the same report
    assert json.loads((out / "report.json").read_text()) == json.loads(
        (ref / "report.json").read_text()
    )


@pytest.mark.parametrize(
    "kill, code, message",
    [
        (signal.SIGKILL, 3, "a worker process died while flying a series"),
        (signal.SIGINT, 0, "series 1: 1/1 docked"),  # Ctrl-C is the campaign's: ignored
    ],
    ids=["SIGKILL", "SIGINT"],
)
@pytest.mark.slow  # 50-56 s each: a campaign, its worker signalled, and the resume
def test_a_worker_killed_alone_ends_the_campaign_and_the_resume_flies_its_series(
    reference, kill, code, message
):
    """Audits: a worker killed (the OOM killer) left multiprocessing's Pool waiting for its
    series for ever; one interrupted alone had its series stored as flown, cut short.  Killed,
    the campaign ends, the finished series kept, and the resume flies the lost one; a worker
    leaves Ctrl-C to the campaign.  Either way the report is the uninterrupted campaign's."""
    root, ref, _ = reference
    out = root / f"worker_{kill.name}"
    args = [sys.executable, "-m", "icedock", "campaign", "--waypoints", str(root / "one.yaml")]
    args += ["--series", "2", "--workers", "1", "--out", str(out)]
    parent = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    db = out / "campaign.sqlite"
    first: set[int] = set()  # the first series' worker

    def workers() -> set[int]:
        return {c for c in children(parent.pid) if b"spawn_main" in _cmdline(c)}

    first_series_stored(parent, db, lambda: first.update(workers()))
    deadline = time.monotonic() + 60  # then the second's worker flies
    second: list[int] = []
    while not second and time.monotonic() < deadline:
        second = sorted(workers() - first)
        time.sleep(0.1)
    time.sleep(5.0)  # its run started (a series: ~20 s), whose handler takes the SIGINT
    os.kill(second[0], kill)
    _, err = parent.communicate(timeout=120)
    assert parent.returncode == code and message in err, err
    if kill == signal.SIGKILL:
        with sqlite3.connect(db) as con:
            assert con.execute("SELECT count(*) FROM series").fetchone()[0] == 1
        res = icedock(*args[3:])
        assert res.returncode == 0, res.stderr
    assert json.loads((out / "report.json").read_text()) == json.loads(
        (ref / "report.json").read_text()
    )


# a campaign in miniature: a spawned worker polls the orphan check as a run's ticks do, for a
# minute at most; the campaign prints its pid and waits
ORPHAN = """
import multiprocessing, sys, time
from icedock.app.campaign import stop_when_orphaned

def worker():
    check = stop_when_orphaned()
    for _ in range(1200):
        check(0.0, 0.0, "leaf")
        time.sleep(0.05)

if __name__ == "__main__":
    assert stop_when_orphaned() is None  # the campaign itself was not spawned by one
    p = multiprocessing.get_context("spawn").Process(target=worker)
    p.start()
    print(p.pid, flush=True)
    p.join()
"""


def test_a_worker_whose_campaign_was_killed_stops_at_its_next_tick(tmp_path):
    """SIGKILL leaves a campaign no say over its workers: each must notice it is orphaned.
    The worker checks every 0.05 s here; 10 s is the bound, for a loaded machine."""
    script = tmp_path / "campaign.py"
    script.write_text(ORPHAN)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    time.sleep(1.0)
    assert alive(worker)  # while its campaign is
    parent.kill()
    parent.wait(timeout=10)
    deadline = time.monotonic() + 10
    while alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not alive(worker), "the orphaned worker runs on"


# the schema of databases written before the series and sequence rows carried their seed,
# configuration and code version (the campaigns of docs/campaigns were stored in it)
EARLIER_SCHEMA = """
CREATE TABLE campaigns (id TEXT PRIMARY KEY, protocol TEXT, config TEXT, camera TEXT,
    seed INTEGER, waypoints TEXT, faults TEXT, code_version TEXT, created REAL);
CREATE TABLE series (campaign TEXT, series INTEGER, seed INTEGER, outcome TEXT, sim_s REAL,
    wall_s REAL, errors TEXT, track TEXT, PRIMARY KEY (campaign, series));
CREATE TABLE sequences (campaign TEXT, series INTEGER, idx INTEGER, waypoint TEXT,
    depth_m REAL, outcome TEXT, failure_class TEXT, start_s REAL, end_s REAL,
    docking_time_s REAL, attempts INTEGER, max_error_m REAL, PRIMARY KEY (campaign, series, idx));
INSERT INTO campaigns VALUES ('c', 'paper', 'paper-replica', 'geometric', 1, 'w', NULL,
    '0.1.0+7b007606aed2', 0);
INSERT INTO series VALUES ('c', 0, 17, 'success', 300, 60, '[]', '[]');
INSERT INTO series VALUES ('c', 1, 23, 'success', 300, 60, '[]', '[]');
INSERT INTO sequences VALUES ('c', 0, 1, 'p30', 1.5, 'success', NULL, 4, 40, 33, 1, 0.05);
INSERT INTO sequences VALUES ('c', 1, 1, 'p30', 2.5, 'failure', 'timeout', 4, 400, NULL, 2, 0.1);
"""


def _columns(db: Path) -> dict[str, list[tuple]]:
    with sqlite3.connect(db) as con:
        return {
            t: con.execute(f"PRAGMA table_info({t})").fetchall()
            for t in ("campaigns", "series", "sequences")
        }


def test_an_earlier_database_is_brought_to_the_schema_with_its_rows(tmp_path, monkeypatch):
    """Resuming or reporting on a database of an earlier version keeps its results: each row
    gains its series' seed and its campaign's configuration and code version, all at once or
    not at all, and new series go in beside them."""
    db = tmp_path / "campaign.sqlite"
    with sqlite3.connect(db) as con:
        con.executescript(EARLIER_SCHEMA)
    earlier = _columns(db)
    # an upgrade that fails on its last column leaves the earlier schema whole
    broken = {t: dict(c) for t, c in campaign._ADDED.items()}
    broken["sequences"]["code_version TEXT"] = "(SELECT nosuch FROM campaigns)"
    monkeypatch.setattr(campaign, "_ADDED", broken)
    with pytest.raises(sqlite3.OperationalError, match="nosuch"):
        campaign.Store(db)
    assert _columns(db) == earlier
    monkeypatch.undo()

    store = campaign.Store(db)
    upgraded = _columns(db)
    fresh = tmp_path / "fresh.sqlite"
    campaign.Store(fresh).close()
    names = {t: [(c[1], c[2]) for c in cols] for t, cols in upgraded.items()}
    # the same columns and types as a database made now (the added ones last)
    assert {t: sorted(c) for t, c in names.items()} == {
        t: sorted((c[1], c[2]) for c in cols) for t, cols in _columns(fresh).items()
    }
    row = dict(store.sequences("c", [0])[0], series=2, outcome="success")
    store.add_series(
        "c",
        {"index": 2, "seed": 29, "outcome": "success", "sim_s": 1.0, "wall_s": 1.0, "errors": []}
        | {"track": [], "code_version": "0.1.0+7b007606aed2", "sequences": [row]},
    )
    rows = store.sequences("c", [0, 1, 2])
    store.close()
    assert [(r["series"], r["depth"], r["seed"], r["outcome"]) for r in rows] == [
        (0, 1.5, 17, "success"),
        (1, 2.5, 23, "failure"),
        (2, 1.5, 29, "success"),
    ]
    assert {(r["config"], r["code_version"]) for r in rows} == {
        ("paper-replica", "0.1.0+7b007606aed2")
    }
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT seed, config FROM series ORDER BY series").fetchall() == [
            (17, "paper-replica"),
            (23, "paper-replica"),
            (29, "paper-replica"),
        ]
    campaign.Store(db).close()  # opened again: nothing left to change
    assert _columns(db) == upgraded


def test_a_bad_waypoints_file_names_file_and_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("waypoints:\n  - {name: a, x: far, y: 1.0}\n")
    out = tmp_path / "out"
    res = icedock("campaign", "--waypoints", str(bad), "--out", str(out))
    assert res.returncode == 2
    assert f"{bad}:2:" in res.stderr and "x" in res.stderr
    assert not out.exists()
    res = icedock("campaign", "--faults", str(bad), "--out", str(out))
    assert res.returncode == 2 and str(bad) in res.stderr and not out.exists()


def test_an_input_the_campaign_would_overwrite_is_refused_and_kept(tmp_path):
    """An audit: waypoints kept as OUT/series_paper.yaml were overwritten by the generated
    mission, and the command then failed reading them back."""
    out = tmp_path / "out"
    out.mkdir()
    waypoints = out / "series_paper.yaml"
    waypoints.write_text(campaign.default_waypoints().read_text())
    before = waypoints.read_text()
    res = icedock("campaign", "--waypoints", str(waypoints), "--out", str(out))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{waypoints}:1:1: the campaign writes this file in --out" in res.stderr
    assert waypoints.read_text() == before and sorted(out.iterdir()) == [waypoints]


def test_a_database_of_another_program_is_refused_untouched(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    db = out / "campaign.sqlite"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE series (a, b)")
    res = icedock("campaign", "--out", str(out))
    assert res.returncode == 2 and "not a campaign's: its tables are series" in res.stderr
    with sqlite3.connect(db) as con:  # the message says untouched: no table added
        assert con.execute("SELECT name FROM sqlite_master").fetchall() == [("series",)]


def test_a_second_campaign_on_the_same_folder_is_refused_while_the_first_runs(tmp_path):
    """An audit: two at once on one --out; the second failed on a UNIQUE constraint and called
    the sound database damaged."""
    out = tmp_path / "out"
    out.mkdir()
    with (out / "campaign.sqlite").open("ab") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running campaign holds it
        res = icedock("campaign", "--out", str(out))
    assert res.returncode == 2 and "another campaign is running in this folder" in res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["campaign.sqlite"]  # nothing written
    assert (out / "campaign.sqlite").stat().st_size == 0


@pytest.mark.parametrize(
    "text, where, message",
    [
        ("cases:\n  - name: snag\n    seires: 3\n", 3, "unknown field 'seires' (did you mean"),
        ("cases:\n  - name: snag\n    fault: []\n", 3, "unknown field 'fault' (did you mean"),
        ("cases:\n  - name: a\nextra: 3\n", 3, "the cases file: unknown field 'extra'"),
        ("cases:\n  - name: a\n  - name: a\n", 3, "'a' is already a case's name"),
        # a case's name is its file in OUT: '../../x' wrote outside it (an audit)
        ("cases:\n  - name: ../../x\n", 2, "'../../x' is no plain name"),
        ("cases:\n  - name: a/b\n", 2, "'a/b' is no plain name"),
        ("cases:\n  - {name: a, series: 100001}\n", 2, "series: a whole number 1 … 10000"),
        # an audit: two cases of the same faults are one series key; it failed after flying
        (
            "cases:\n  - {name: a, faults: [{type: current, velocity_mps: [0.05, 0, 0]}]}\n"
            "  - name: b\n    faults: [{type: current, velocity_mps: [0.05, 0, 0]}]\n",
            4,
            "cases[1].faults: the same faults as case 'a'",
        ),
        # and 'A' and 'A.yaml' wrote faults/A.yaml as a folder and as a file
        (
            "cases:\n  - {name: A}\n  - {name: A.yaml, faults: [{type: dvl_dropout}]}\n",
            3,
            "'A.yaml' and case 'A' would write one path",
        ),
    ],
)
def test_a_fault_case_with_a_misspelt_field_is_refused_where_it_is(tmp_path, text, where, message):
    """A typo must not fly a case without its faults (it flew clean, once a series)."""
    path = tmp_path / "cases.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        campaign.load_fault_cases(path)
    [d] = err.value.diagnostics
    assert d.line == where and message in d.message, d


def test_the_faults_protocol_reports_each_case_with_its_faults(tmp_path):
    (tmp_path / "one.yaml").write_text(ONE)
    cases = tmp_path / "cases.yaml"
    cases.write_text(
        "cases:\n  - name: current\n    series: 2\n"
        "    faults: [{type: current, velocity_mps: [0.05, -0.03, 0.0]}]\n"
    )
    out = tmp_path / "out"
    res = icedock(
        "campaign",
        "--protocol",
        "faults",
        "--faults",
        str(cases),
        "--waypoints",
        str(tmp_path / "one.yaml"),
        "--series",  # given, it is every case's count, not the file's 2 (it was ignored)
        "1",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["protocol"] == "faults" and rep["n"] == 1
    assert (
        list(rep["per_fault"]) == ["current"] and "current" in rep["per_fault"]["current"]["faults"]
    )
    assert rep["sequences"][0]["case"] == "current"
    assert "| current |" in (out / "report.md").read_text()
    case = json.loads((out / "faults" / "current" / "report.json").read_text())
    assert case["n"] == 1 and case["paper"] is None and rep["paper"] is None  # no faulted figures
    assert "the paper" not in (out / "faults" / "current" / "report.md").read_text()
    # over every case, the fields and plots of any campaign (an audit found them missing)
    assert rep["camera"] == "geometric" and rep["per_config"]["icedock"]["n"] == 1
    assert sum(r["n"] for r in rep["per_waypoint_depth"].values()) == 1
    for name in PLOTS:
        assert (out / name).stat().st_size > 0, name
    # a bad case stops everything before anything is written
    cases.write_text("cases:\n  - name: x\n    faults: [{type: curent}]\n")
    res = icedock(
        "campaign", "--protocol", "faults", "--faults", str(cases), "--out", str(tmp_path / "o2")
    )
    assert (
        res.returncode == 2
        and f"{cases}:3:" in res.stderr
        and "did you mean 'current'" in res.stderr
    )
    assert not (tmp_path / "o2").exists()


@pytest.mark.slow  # 100 s: a Ray head, two campaigns on it and one on a cluster of its own
def test_the_ray_backend_on_a_local_head_gives_the_local_backends_report(reference, tmp_path):
    root, ref, _ = reference
    ray_cli = [sys.executable, "-m", "ray.scripts.scripts"]
    with socket.socket() as s:  # a free loopback port for the head
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    head = [*ray_cli, "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port)]
    head += ["--num-cpus", "2", "--include-dashboard", "false", "--disable-usage-stats"]
    # Ray >= 2.61 authenticates every cluster: the head and the driver share one token
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    # no cluster started here yet: ray.init said so after the database was written (an audit)
    res = icedock("campaign", "--backend", "ray", "--address", "auto", "--out", str(tmp_path / "a"))
    assert res.returncode == 2 and "--address auto: no Ray cluster running here" in res.stderr
    assert not (tmp_path / "a").exists()
    started = subprocess.run(head, capture_output=True, text=True, env=env)
    assert started.returncode == 0, started.stderr
    try:
        out = tmp_path / "ray"
        address = f"127.0.0.1:{port}"
        # a driver the cluster refuses (no token) is refused before anything is written
        tokenless = {k: v for k, v in env.items() if k != "RAY_AUTH_TOKEN"}
        res = icedock(
            "campaign", "--backend", "ray", "--address", address, "--out", str(out), env=tokenless
        )
        # Ray words it "Authentication failed" or "Token authentication is enabled ...", by timing
        assert res.returncode == 2 and "authentication" in res.stderr.lower(), res.stderr
        assert not out.exists()
        small_campaign(root, out, "--backend", "ray", "--address", address, env=env)
        assert json.loads((out / "report.json").read_text()) == json.loads(
            (ref / "report.json").read_text()
        )
        # without --address, a cluster of its own, not the head `ray start` recorded in
        # /tmp/ray (an audit: Ray joined that one, and refused the campaign's num_cpus there)
        own = tmp_path / "own"
        res = icedock("campaign", "--waypoints", root / "one.yaml", "--backend", "ray",
                      "--workers", "1", "--out", own, env=env)  # fmt: skip
        assert res.returncode == 0, res.stderr
        assert json.loads((own / "report.json").read_text())["n"] == 1
    finally:
        subprocess.run([*ray_cli, "stop"], capture_output=True, env=env)


def test_the_code_version_covers_the_packages_the_numbers_depend_on(monkeypatch):
    """Another mujoco (or numpy, scipy, OpenCV, py_trees) is another campaign: its series are
    not resumed into one flown with the installed ones."""
    import importlib.metadata

    def version() -> str:
        campaign.code_version.cache_clear()  # it is computed once per process
        return campaign.code_version()

    installed = version()
    assert version() == installed  # a function of what is installed only
    real = importlib.metadata.version
    for dependency in campaign.RESULT_DEPENDENCIES:
        monkeypatch.setattr(
            importlib.metadata,
            "version",
            lambda name, d=dependency: real(name) + (".post1" if name == d else ""),
        )
        assert version() != installed, dependency
    monkeypatch.undo()
    assert version() == installed


def test_results_of_other_code_are_refused_and_not_stored(tmp_path):
    from icedock.app import campaign_backends, campaign_command

    store = campaign.Store(tmp_path / "campaign.sqlite")
    alien = {"code_version": "0.0.1+000000000000", "key": "k", "index": 0, "recording": None}
    with pytest.raises(campaign_backends.BackendError, match="install the same icedock"):
        campaign_command._store_all(iter([alien]), 1, store, {}, {})
    assert store.done("k") == set()
    store.close()


def test_address_without_ray_backend_is_refused(tmp_path):
    res = icedock("campaign", "--address", "127.0.0.1:1", "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "--address needs --backend ray" in res.stderr
    assert not (tmp_path / "o").exists()


def test_record_failures_keeps_the_failed_series_recording_only(tmp_path):
    from icedock.app.recording import read_chunks

    (tmp_path / "one.yaml").write_text(ONE)
    dead = tmp_path / "dead.yaml"  # both surge thrusters dead: the sequence cannot dock
    dead.write_text(
        "- {type: thruster_failure, thruster: surge_port, mode: dead, start_s: 0.0}\n"
        "- {type: thruster_failure, thruster: surge_starboard, mode: dead, start_s: 0.0}\n"
    )
    out = tmp_path / "out"
    res = icedock(
        "campaign",
        "--waypoints",
        str(tmp_path / "one.yaml"),
        "--faults",
        str(dead),
        "--record-failures",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["successes"] == 0 and rep["sequences"][0]["failure_class"] == "thruster_failure"
    kept = list((out / "recordings").iterdir())
    # named by its campaign's id too: another campaign in this --out keeps its own series 0
    (key,) = sqlite3.connect(out / "campaign.sqlite").execute("SELECT id FROM campaigns").fetchone()
    assert [p.name for p in kept] == [f"series_0000_{key}.rrd"]
    assert sum(b.num_rows for b in read_chunks(kept[0])["/world/vehicle/truth"]) > 0


def test_a_series_that_cannot_start_is_not_stored_and_the_campaign_exits_3(tmp_path):
    # an environment failure (no display for GLX's rendered camera), not a result: stored as
    # internal_error, a resume once it is fixed would never fly it
    (tmp_path / "one.yaml").write_text(ONE)
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    res = icedock(
        "campaign", "--waypoints", tmp_path / "one.yaml", "--series", "2", "--camera", "render",
        "--out", out, env={**env, "MUJOCO_GL": "glx"},
    )  # fmt: skip
    assert res.returncode == 3, res.stderr
    assert "2 of 2 series could not start, and are not stored" in res.stderr
    assert "OpenGL" in res.stderr and "run again to fly them" in res.stderr
    assert sqlite3.connect(out / "campaign.sqlite").execute("SELECT * FROM series").fetchall() == []
    assert json.loads((out / "report.json").read_text())["n"] == 0


@pytest.mark.parametrize(
    "written",
    [
        "- {type: current, velocity_mps: [0.06, 0, 0]}\n",
        "faults:\n  - type: current\n    velocity_mps: [0.06, 0, 0]\n",
    ],
)
def test_an_occluded_campaign_given_faults_flies_occluded_under_them_too(tmp_path, written):
    from icedock.sim.faults import load_faults_text

    user = tmp_path / "current.yaml"
    user.write_text(written)
    occluded = campaign.CampaignSpec("occluded", faults=user)
    (task,) = campaign.series_tasks(occluded, "k", set(), record=False)
    assert [f.type for f in load_faults_text(task.faults_yaml)] == ["marker_occlusion", "current"]
    paper = campaign.CampaignSpec("paper", faults=user)  # no faults of its own: the file's text
    assert campaign.series_tasks(paper, "k", set(), record=False)[0].faults_yaml == written


def test_a_pipe_as_an_input_file_is_refused(tmp_path):
    # read more than once (checked, keyed, flown): the second read of a pipe is empty, and a
    # campaign given --faults <(...) flew without faults
    fifo = tmp_path / "faults.yaml"
    os.mkfifo(fifo)
    res = icedock("campaign", "--faults", fifo, "--out", tmp_path / "out")
    assert res.returncode == 2 and f"{fifo} is not a regular file (a pipe?)" in res.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("k1, n1, k2, n2", [(56, 70, 48, 80), (500, 500, 194, 201), (3, 10, 9, 10)])
def test_the_config_difference_interval_is_newcombes(k1, n1, k2, n2):
    from statsmodels.stats.proportion import confint_proportions_2indep

    ref = confint_proportions_2indep(k1, n1, k2, n2, method="newcomb", compare="diff")
    np.testing.assert_allclose(campaign.newcombe(k1, n1, k2, n2), ref, atol=1e-5)


@pytest.mark.slow  # 77 s: two configurations' campaigns
def test_both_configurations_on_the_same_seeds_report_their_difference(reference):
    root, ref, _ = reference
    out = root / "both"
    small_campaign(root, out)
    small_campaign(root, out, "--config", "paper-replica")
    rep = json.loads((out / "report.json").read_text())
    assert rep["config"] == "paper-replica" and set(rep["per_config"]) == set(campaign.CONFIGS)
    ours = json.loads((ref / "report.json").read_text())
    assert rep["per_config"]["icedock"]["successes"] == ours["successes"]
    assert rep["per_config"]["paper-replica"]["successes"] == rep["successes"]
    diff = rep["config_difference"]
    assert diff["difference"] == pytest.approx((ours["successes"] - rep["successes"]) / 2)
    assert diff["newcombe_95"][0] <= diff["difference"] <= diff["newcombe_95"][1]
    assert "Newcombe 95 %" in (out / "report.md").read_text()
    first_try = {
        c: {(s["series"], s["index"]) for s in r["sequences"] if s["outcome"] == "success"
            and s["attempts"] == 1} for c, r in (("icedock", ours), ("paper-replica", rep))
    }  # fmt: skip
    for c, keys in first_try.items():
        assert rep["per_config"][c]["first_attempt"]["successes"] == len(keys)
    paired = diff["first_attempt_paired"]
    assert paired["only_first"] == len(first_try["icedock"] - first_try["paper-replica"])
    assert paired["only_second"] == len(first_try["paper-replica"] - first_try["icedock"])
    assert (
        rep["per_config"]["paper-replica"]["docking_time_s"]["max"] == rep["docking_time_s"]["max"]
    )


def test_paired_first_attempts_count_the_discordant_sequences():
    """Ten sequences both configurations fly: the second needs a retry in three and fails one.
    The exact McNemar test of 4 discordant pairs all one way is 2 × (1/2)^4."""
    first = [{"series": 0, "index": i, "outcome": "success", "attempts": 1} for i in range(10)]
    second = [dict(r, attempts=2 if r["index"] < 3 else 1) for r in first]
    second[9]["outcome"] = "failure"
    paired = campaign._paired_first_attempts(first, second)
    assert paired == {"only_first": 4, "only_second": 0, "mcnemar_p": 0.125}
    assert campaign._paired_first_attempts(second, first)["only_second"] == 4


def test_an_attempt_that_reached_the_end_stop_was_not_stuck():
    """Occluded campaign, series 4 sequence 8 (docs/campaigns.md): three glideslope aborts,
    two after brushing an arm, twice with the vehicle docked in truth. That is a score abort;
    stuck-undetected is an attempt caught on an arm, short of the end stop."""

    def attempt(error, arm, distance):
        return {"error": error, "arm_contact": arm, "min_distance_m": distance, "claimed": False,
                "truth": distance < 0.01}  # fmt: skip

    aborted = [attempt("score:Glideslope=0.00", arm, d) for arm, d in
               ((False, 0.0022), (True, 0.0141), (True, 0.0034))]  # fmt: skip
    assert campaign._failure_class({}, aborted, [], [], 0.0, 1.0, math.inf) == "score_abort"
    caught = [attempt("timeout", True, 1.2)]
    assert campaign._failure_class({}, caught, [], [], 0.0, 1.0, math.inf) == "stuck_undetected"
    detected = [attempt("stuck", True, 1.2), attempt("timeout", True, 1.1)]
    assert campaign._failure_class({}, detected, [], [], 0.0, 1.0, math.inf) == "stuck_detected"


def test_a_sequence_that_failed_before_the_run_raised_keeps_its_own_class():
    """An audit: a series whose simulation raised in its 7th sequence classed the 1st, aborted
    on scores long before, internal_error too.  The sequences from the one that raised on are
    internal_error."""
    plan = campaign.SeriesPlan([campaign.WaypointSpec("a", 7, 0)], [1.5, 3.5])
    events = [
        {"node": "X/SubTree(seq01)", "status": "RUNNING", "t": 4.0},
        {"node": "X/SubTree(seq01)", "status": "FAILURE", "t": 190.0},
        {"node": "X/SubTree(seq02)", "status": "RUNNING", "t": 190.0},
        {"t": 220.0, "error": "m.yaml:9:5: trees.X/...: raised ValueError: boom"},
    ]
    attempts = [
        {"start_s": s, "end_s": s + 30, "claimed": False, "truth": False,
         "error": "score:Glideslope=0.10", "arm_contact": False, "min_distance_m": 0.5}
        for s in (60, 100, 140)
    ]  # fmt: skip
    summary = {"outcome": "error", "events": events, "attempts": attempts, "sim_time_s": 250.0}
    rows = campaign.judge_sequences(summary, plan, [], 0)
    assert [r["failure_class"] for r in rows] == ["score_abort", "internal_error"]
    # an unstable simulation leaves no event: it raised as the run ended, in the 2nd
    summary["events"] = events[:3]
    rows = campaign.judge_sequences(summary, plan, [], 0)
    assert [r["failure_class"] for r in rows] == ["score_abort", "internal_error"]


@pytest.mark.parametrize(
    "address, why",
    [
        ("127.0.0.1:1", "nothing answers there"),
        ("nohost", "expected host:port"),
        # "auto" with no cluster: in the local-head test, before its head starts (Ray finds
        # any cluster running on the machine, such as that test's, running beside this one)
    ],
)
def test_a_ray_address_nothing_answers_at_is_refused_before_anything_is_written(
    tmp_path, address, why
):
    """ray.init retried such an address for ever (an audit waited 590 s)."""
    pytest.importorskip("ray")
    out = tmp_path / "o"
    res = icedock("campaign", "--backend", "ray", "--address", address, "--out", str(out))
    assert res.returncode == 2 and why in res.stderr and not out.exists(), res.stderr
