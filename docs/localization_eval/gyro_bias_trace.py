"""The estimator's gyro-bias estimate along a replay, per aiding set (docs/localization_eval.md:
dead reckoning's drift).

    python docs/localization_eval/gyro_bias_trace.py LOG.mcap dr markers
"""

import argparse
import dataclasses
from pathlib import Path

import numpy as np
from icedock.app import sensor_log
from icedock.app.replay import AIDING_SETS
from icedock.app.sensor_log import Step
from icedock.contracts import ImuSample
from icedock.estimation.ins import BG, E_BG
from icedock.estimation.service import AIDING

DEG_PER_H = np.rad2deg(1.0) * 3600.0
ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("log", type=Path, help="an icedock run's --log (MCAP)")
ap.add_argument("aiding", nargs="+", choices=sorted(AIDING_SETS), help="aiding sets to replay")
args = ap.parse_args()
log = sensor_log.read_log(args.log)
for name in args.aiding:
    config = dataclasses.replace(log.setup.config, aiding=AIDING_SETS[name])
    service = dataclasses.replace(log.setup, config=config).build()
    every = 40.0
    for event in log.events:
        if isinstance(event, Step):
            service.advance(event.t)
            if event.t >= every and service.filter is not None:
                every += 40.0
                bias = service.filter.x.e[0, E_BG] * DEG_PER_H
                sigma = np.sqrt(service.filter.p[BG, BG][2, 2]) * DEG_PER_H
                print(
                    f"{name} {event.t:7.1f} s  gyro bias {np.round(bias, 1)} °/h, σ_z {sigma:.0f}"
                )
        elif isinstance(event, ImuSample) or type(event) in AIDING:
            service.push(event)
