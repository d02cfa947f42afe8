"""Fly one series of a campaign again, alone, with a Rerun recording and a trace of the estimate.

    python docs/campaigns/refly_series.py --config paper-replica --seed 1 --index 4 \
        --until 420 --out refly

The series is the campaign's own (the same series seed, mission and faults as
``icedock campaign --protocol P --config C --seed S`` gives its series ``--index``; a case of
``--protocol faults`` is ``--protocol paper --faults OUT/faults/CASE.yaml``, the case's fault
file as that campaign wrote it, index 0), flown with
``campaign.series_mission`` through ``Run``, geometric camera.  It writes ``OUT/series.rrd``,
``OUT/summary.json`` and ``OUT/trace.csv``: per control step the time, truth and estimated
position (n, e, d), the estimated body velocity, the estimate's 1σ of north and east
position and velocity, of depth, the estimated nose in the told dock frame (what FinishDocking
measures against its completion distance) and whether the end-stop switch last read closed —
what docs/campaigns.md's failure analyses read.
"""

import argparse
import json
from pathlib import Path

import numpy as np
from icedock.app import campaign
from icedock.app.runtime import Run, RunOptions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--protocol", default="paper", choices=sorted(campaign.PROTOCOLS))
    ap.add_argument("--config", default="icedock", choices=campaign.CONFIGS)
    ap.add_argument("--seed", type=int, default=1, help="the campaign's --seed")
    ap.add_argument("--index", type=int, required=True, help="the series' index (from 0)")
    ap.add_argument("--faults", type=Path, default=None, help="the campaign's fault file")
    ap.add_argument("--until", type=float, default=None, help="simulated s to stop at")
    ap.add_argument("--out", type=Path, default=Path("refly"))
    a = ap.parse_args()
    spec = campaign.CampaignSpec(
        protocol=a.protocol, config=a.config, seed=a.seed, series=a.index + 1, faults=a.faults
    )
    (task,) = campaign.series_tasks(spec, spec.key(), set(range(a.index)), record=True)
    a.out.mkdir(parents=True, exist_ok=True)
    mission = a.out / "series.yaml"
    mission.write_text(campaign.series_mission(task.plan, task.protocol), encoding="utf-8")
    faults = None
    if task.faults_yaml is not None:
        faults = a.out / "faults.yaml"
        faults.write_text(task.faults_yaml, encoding="utf-8")
    budget = campaign.SEQUENCE_BUDGET_S * len(task.plan.sequences())
    run = Run(
        RunOptions(
            mission=mission,
            seed=task.seed,
            faults=faults,
            max_sim_time=budget if a.until is None else a.until,
            localization=campaign.localization_config(task.config),
            record=a.out / "series.rrd",
        )
    )
    rows: list[list[float]] = []
    told = run.vehicle.executive.context  # what the vehicle is told and reads, not truth

    def trace(t, truth, est) -> None:
        sd = np.sqrt(np.diag(est.covariance)[[0, 1, 6, 7, 2]])
        nose = told.dock.to_dock(est.position + est.c_b_n @ told.body.nose_b)
        closed = float(told.dock_contact.closed(t))
        rows.append([t, *truth.position, *est.position, *est.velocity_b, *sd, *nose, closed])

    run.evaluation.listeners.append(trace)
    summary = run.execute()
    (a.out / "summary.json").write_text(
        json.dumps(summary, default=str, indent=1), encoding="utf-8"
    )
    header = (
        "t,truth_n,truth_e,truth_d,est_n,est_e,est_d,v_fwd,v_stbd,v_down,sd_n,sd_e,sd_vn,sd_ve,"
        "sd_d,nose_x,nose_y,nose_z,switch_closed"
    )
    np.savetxt(a.out / "trace.csv", np.array(rows), delimiter=",", header=header, comments="")
    print(
        f"series {a.index}, seed {task.seed}: {summary['outcome']} at {summary['sim_time_s']:.1f} s"
    )


if __name__ == "__main__":
    main()
