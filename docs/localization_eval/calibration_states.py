"""What each calibration state is worth on a logged run (docs/localization.md, "Calibration
errors as states"): the log replayed with every calibration prior the run was told, and with
some of them set to 0, so that the filter takes those calibrations as exact.

    python docs/localization_eval/calibration_states.py LOG [--aiding full]

Prints one Markdown row per variant: the position error against truth (mean, p95, max), the
heading error and the NEES over (δp, δθ, δv), 9 dof.
"""

import argparse
import dataclasses
from pathlib import Path

from icedock.app import sensor_log
from icedock.app.replay import replay
from icedock.contracts import CalibrationPrior


def variants(told: CalibrationPrior) -> dict[str, CalibrationPrior]:
    """The told priors, each group taken as exact in turn, and all of them."""
    survey = told.usbl_transceiver
    exact_survey = (
        None
        if survey is None
        else dataclasses.replace(survey, sigma_position=0.0, sigma_heading=0.0)
    )
    return {
        "every calibration a state": told,
        "USBL survey exact": dataclasses.replace(told, usbl_transceiver=exact_survey),
        "DVL alignment exact": dataclasses.replace(told, dvl_alignment_sigma=0.0),
        "camera alignment exact": dataclasses.replace(told, camera_alignment_sigma=0.0),
        "every calibration exact": CalibrationPrior(exact_survey, 0.0, 0.0),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("log", type=Path)
    parser.add_argument("--aiding", default="full", choices=["dr", "markers", "usbl", "full"])
    args = parser.parse_args()
    log = sensor_log.read_log(args.log)
    header = "error mean / p95 / max (m) | heading mean (°) | NEES"
    print(f"| `{args.aiding}`, the filter's priors | {header} |")
    print("| --- | --- | --- | --- |")
    for name, calibration in variants(log.setup.calibration).items():
        setup = dataclasses.replace(log.setup, calibration=calibration)
        m = replay(dataclasses.replace(log, setup=setup), args.aiding).metrics()
        e = m["truth"]
        print(
            f"| {name} | {e['mean']:.3f} / {e['p95']:.3f} / {e['max']:.3f} "
            f"| {m['heading_deg']['mean']:.2f} | {m['nees_mean']:.1f} |"
        )


if __name__ == "__main__":
    main()
