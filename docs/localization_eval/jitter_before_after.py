"""The USBL jitter before and after the base's survey sigma in the fix covariance, on the same
world and seed (docs/localization_eval.md, "USBL jitter").

    python docs/localization_eval/jitter_before_after.py missions/under_ice_survey.yaml 400 before
    python docs/localization_eval/jitter_before_after.py missions/under_ice_survey.yaml 400 after

Flies MISSION for SECONDS with seed 1, logs it, replays the log with the run's configuration
and prints the error against truth, the NEES and ``position_step_mm``.  ``before`` builds the
USBL base without its survey sigma (what the base reported before bd422c2).
"""

import json
import sys
import tempfile
from pathlib import Path

import icedock.app.parts as parts
from icedock.app import sensor_log
from icedock.app.replay import replay
from icedock.app.runtime import Run, RunOptions

mission, seconds, which = Path(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
if which == "before":
    base = parts.UsblBase
    parts.UsblBase = lambda *a, **k: base(*a, **{**k, "survey_sigma": (0.0, 0.0)})
log = Path(tempfile.mkdtemp()) / f"{which}.mcap"
Run(RunOptions(mission=mission, seed=1, max_sim_time=seconds, log=log)).execute()
metrics = replay(sensor_log.read_log(log)).metrics()
print(which, json.dumps({k: metrics[k] for k in ("truth", "nees_mean", "position_step_mm")}))
