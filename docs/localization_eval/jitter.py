"""The USBL jitter of a run: the estimate's position steps at USBL updates against those between
them, with the error against truth and the NEES (docs/localization_eval.md, "USBL jitter").

    python docs/localization_eval/jitter.py missions/under_ice_survey.yaml 400

Flies MISSION for SECONDS with seed 1, logs it, replays the log with the run's configuration
and prints the error against truth, the NEES and ``position_step_mm``.  The figures before the
survey states (the base adding its survey σ to every fix, and before that nothing) were
measured with this script's earlier form at 5bd4e34; they are in the doc.
"""

import argparse
import json
import tempfile
from pathlib import Path

from icedock.app import sensor_log
from icedock.app.replay import replay
from icedock.app.runtime import Run, RunOptions

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("mission", type=Path)
ap.add_argument("seconds", type=float, help="simulated seconds to fly")
args = ap.parse_args()
mission, seconds = args.mission, args.seconds
log = Path(tempfile.mkdtemp()) / "jitter.mcap"
Run(RunOptions(mission=mission, seed=1, max_sim_time=seconds, log=log)).execute()
metrics = replay(sensor_log.read_log(log)).metrics()
print(json.dumps({k: metrics[k] for k in ("truth", "nees_mean", "position_step_mm")}))
